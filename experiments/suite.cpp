#include "experiments/suite.h"

#include <algorithm>
#include <ostream>

#include "experiments/unit_runner.h"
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

  // Each study is a complete run directory of its own, run by runInDirectory (experiments/unit_runner.h)
  // under a manifest with the suite's provenance. On --resume a study whose manifest says success is kept
  // as it is, an unfinished one continues from its units/ checkpoints.
  // The studies run one after another: the largest of them, each at its defaults with the suite's seeds.
  std::int64_t estimateMemoryBytes(int jobs) const override {
    std::int64_t most = 0;
    for (const auto& s : config_.studies) {
      auto study = makeStudy(s);
      study->configure(parseToml(defaultConfigText(s), "experiments/configs/" + s + ".toml"));
      study->setSeeds(config_.seeds);
      most = std::max(most, study->estimateMemoryBytes(jobs));
    }
    return most;
  }

  void run(RunContext& ctx) override {
    for (const auto& s : config_.studies) {
      const auto dir = ctx.dir / s;
      const bool resume = ctx.resume && std::filesystem::exists(dir / "config.toml") &&
                          std::filesystem::exists(dir / "manifest.json");
      reports::RunManifest m;
      if (ctx.manifest) m = *ctx.manifest;  // version, git revision, host, CPU, threads, jobs, start time
      m.resumed.clear();
      if (resume) {
        const reports::RunManifest saved = readRunManifest(dir);
        if (saved.status == "success") {
          for (const auto& f : saved.outputs) ctx.outputs.push_back(s + "/" + f);
          if (!ctx.quiet) *ctx.log << s << ": already complete, kept (" << (dir / "summary.md").string() << ")\n";
          continue;
        }
        m.start_time = saved.start_time;
        m.resumed = saved.resumed;
        m.resumed.push_back(reports::nowIso8601());
      } else {
        m.start_time = reports::nowIso8601();
      }
      auto study = makeStudy(s);
      if (resume) {
        const auto config = dir / "config.toml";
        study->configure(parseToml(reports::readFile(config), config.string()));
      } else {
        study->configure(parseToml(defaultConfigText(s), "experiments/configs/" + s + ".toml"));
        reports::prepareRunDirectory(dir, true);
      }
      study->setSeeds(ctx.seeds);
      reports::writeFileAtomic(dir / "config.toml", study->resolvedConfig());
      m.study = s;
      m.seeds = ctx.seeds;
      m.command_line = "part of the didactic suite in " + ctx.dir.string() + (ctx.manifest ? ": " + ctx.manifest->command_line : "");
      RunContext sub = ctx;
      sub.resume = resume;
      runInDirectory(*study, dir, m, sub);  // each study runs its units up to --jobs at once
      for (const auto& f : m.outputs) ctx.outputs.push_back(s + "/" + f);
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
