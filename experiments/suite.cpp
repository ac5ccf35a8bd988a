#include "experiments/suite.h"

#include <chrono>
#include <ostream>

#include "experiments/resume.h"
#include "reports/atomic_file.h"
#include "reports/run_directory.h"

namespace skillspace::experiments {

namespace {

class Suite final : public ConfiguredStudy<SuiteConfig> {
 public:
  std::string name() const override { return "didactic"; }
  std::string description() const override {
    return "the didactic suite: multigoal, duplicate-tasks and two-goal, all variants (the main job)";
  }

  // Each study is a complete run directory of its own. On --resume a study whose manifest says success is
  // kept as it is, an unfinished one continues from its units/ checkpoints (experiments/resume.h).
  void run(RunContext& ctx) override {
    for (const auto& s : config_.studies) {
      const auto dir = ctx.dir / s;
      const bool resume = ctx.resume && std::filesystem::exists(dir / "config.toml") &&
                          std::filesystem::exists(dir / "manifest.json");
      ResumableManifest rm;
      if (resume) {
        rm = readResumableManifest(dir);
        if (rm.manifest.status == "success") {
          for (const auto& f : rm.manifest.outputs) ctx.outputs.push_back(s + "/" + f);
          if (!ctx.quiet) *ctx.log << s << ": already complete, kept (" << (dir / "summary.md").string() << ")\n";
          continue;
        }
      }
      auto study = makeStudy(s);
      if (resume) {
        const auto config = dir / "config.toml";
        study->configure(parseToml(reports::readFile(config), config.string()));
        rm.resumed.push_back(reports::nowIso8601());
      } else {
        study->configure(parseToml(defaultConfigText(s), "experiments/configs/" + s + ".toml"));
        reports::prepareRunDirectory(dir, true);
      }
      study->setSeeds(ctx.seeds);
      reports::writeFileAtomic(dir / "config.toml", study->resolvedConfig());
      reports::RunManifest& m = rm.manifest;
      m.study = s;
      m.seeds = ctx.seeds;
      m.threads = ctx.threads;
      rm.jobs = ctx.jobs;  // each study runs its units up to --jobs at once (sub = ctx below)
      m.command_line = "part of the didactic suite in " + ctx.dir.string();
      if (!resume) m.start_time = reports::nowIso8601();
      m.status = "running";
      writeResumableManifest(dir, rm);
      RunContext sub = ctx;
      sub.dir = dir;
      sub.resume = resume;
      sub.outputs = {"config.toml", "manifest.json"};
      const auto t0 = std::chrono::steady_clock::now();
      study->run(sub);
      m.end_time = reports::nowIso8601();
      m.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      m.status = "success";
      m.outputs = sub.outputs;
      writeResumableManifest(dir, rm);
      RunUnits::remove(dir);
      for (const auto& f : sub.outputs) ctx.outputs.push_back(s + "/" + f);
      if (!ctx.quiet) *ctx.log << s << ": " << (dir / "summary.md").string() << " (" << m.wall_seconds << " s)\n";
    }
    report(ctx.dir, *ctx.log);
    ctx.outputs.push_back("summary.md");
  }

  std::vector<std::string> report(const std::filesystem::path& dir, std::ostream& log) override {
    std::string md = "# The didactic suite\n\nOne section per study, each from its own `summary.md`.\n\n";
    for (const auto& s : config_.studies) {
      if (!std::filesystem::exists(dir / s / "manifest.json")) continue;
      makeStudy(s)->report(dir / s, log);
      md += "## " + s + "\n\n" + reports::readFile(dir / s / "summary.md") + "\n";
    }
    reports::writeFileAtomic(dir / "summary.md", md);
    return {"summary.md"};
  }
};

}  // namespace

std::unique_ptr<Study> makeSuiteStudy() { return std::make_unique<Suite>(); }

}  // namespace skillspace::experiments
