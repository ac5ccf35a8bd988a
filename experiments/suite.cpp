#include "experiments/suite.h"

#include <Eigen/Core>
#include <algorithm>
#include <exception>
#include <mutex>
#include <ostream>
#include <streambuf>
#include <string>
#include <thread>

#include "experiments/unit_runner.h"
#include "reports/atomic_file.h"
#include "reports/run_directory.h"

namespace skillspace::experiments {

namespace {

// An ostream whose lines reach `out` whole, under a mutex shared by the suite's concurrent studies.
class LineLog {
 public:
  LineLog(std::ostream& out, std::mutex& mutex) : buf_(out, mutex), stream_(&buf_) {}
  std::ostream& stream() { return stream_; }

 private:
  // Unbuffered: every character comes to overflow(), which keeps the line until its '\n'.
  class Buf : public std::streambuf {
   public:
    Buf(std::ostream& out, std::mutex& mutex) : out_(out), mutex_(mutex) {}
    ~Buf() override {
      if (!line_.empty()) write();
    }

   protected:
    int_type overflow(int_type c) override {
      if (traits_type::eq_int_type(c, traits_type::eof())) return traits_type::not_eof(c);
      line_ += traits_type::to_char_type(c);
      if (c == '\n') write();
      return c;
    }

   private:
    void write() {
      std::lock_guard<std::mutex> lock(mutex_);
      out_ << line_ << std::flush;
      line_.clear();
    }
    std::ostream& out_;
    std::mutex& mutex_;
    std::string line_;
  };
  Buf buf_;
  std::ostream stream_;
};

class Suite final : public ConfiguredStudy<SuiteConfig> {
 public:
  std::string name() const override { return "didactic"; }
  std::string description() const override {
    return "the didactic suite: multigoal, duplicate-tasks and two-goal, all variants (the main job)";
  }

  // Each study is a complete run directory of its own, run by runInDirectory (experiments/unit_runner.h)
  // under a manifest with the suite's provenance. On --resume a study whose manifest says success is kept
  // as it is, an unfinished one continues from its units/ checkpoints.
  // The largest of the studies, each at its defaults with the suite's seeds (side by side they still hold at
  // most `jobs` units at once: the slots).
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

  // With --jobs above 1 the studies run side by side, sharing `jobs` unit slots (JobSlots): a study
  // with fewer units left than free cores no longer leaves a core idle while the next study waits. Each
  // unit's results do not depend on what runs beside it, so the outputs are the same as one after another.
  // A free slot goes to the study whose units cost the most (Study::unitCost), so that the longest units
  // start first and the run does not end on one of them alone.
  // Their log lines go out whole (LineLog) and their progress as whole lines.
  void run(RunContext& ctx) override {
    const auto& studies = config_.studies;
    std::vector<std::vector<std::string>> outputs(studies.size());
    if (ctx.jobs <= 1 || studies.size() <= 1) {
      for (std::size_t i = 0; i < studies.size(); ++i) outputs[i] = runStudy(studies[i], ctx, *ctx.log);
    } else {
      Eigen::initParallel();
      auto slots = std::make_shared<JobSlots>(ctx.jobs);
      std::mutex log_mutex;
      std::vector<std::exception_ptr> errors(studies.size());
      std::vector<std::thread> threads;
      for (std::size_t i = 0; i < studies.size(); ++i) {
        threads.emplace_back([&, i] {
          try {
            LineLog log(*ctx.log, log_mutex);
            RunContext sub = ctx;
            sub.slots = slots;
            sub.progress_tty = 0;
            outputs[i] = runStudy(studies[i], sub, log.stream());
          } catch (...) {
            errors[i] = std::current_exception();
          }
        });
      }
      for (auto& t : threads) t.join();
      for (const auto& e : errors)  // the first study's error in config order; the others' results are kept
        if (e) std::rethrow_exception(e);
    }
    for (std::size_t i = 0; i < studies.size(); ++i)
      for (const auto& f : outputs[i]) ctx.outputs.push_back(studies[i] + "/" + f);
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

 private:
  // One study of the suite into ctx.dir/<s>; returns its outputs (relative to its directory).
  std::vector<std::string> runStudy(const std::string& s, const RunContext& ctx, std::ostream& log) const {
    const auto dir = ctx.dir / s;
    const bool resume = ctx.resume && std::filesystem::exists(dir / "config.toml") &&
                        std::filesystem::exists(dir / "manifest.json");
    reports::RunManifest m;
    if (ctx.manifest) m = *ctx.manifest;  // version, git revision, host, CPU, threads, jobs, start time
    m.resumed.clear();
    if (resume) {
      const reports::RunManifest saved = readRunManifest(dir);
      if (saved.status == "success") {
        if (!ctx.quiet) log << s << ": already complete, kept (" << (dir / "summary.md").string() << ")\n";
        return saved.outputs;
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
    sub.slot_priority = study->unitCost();  // the longest units first (JobSlots)
    sub.resume = resume;
    sub.log = &log;
    sub.outputs.clear();
    runInDirectory(*study, dir, m, sub);  // up to --jobs units at once (of this study, or of all with slots)
    if (!ctx.quiet) log << s << ": " << (dir / "summary.md").string() << " (" << m.wall_seconds << " s)\n";
    return m.outputs;
  }
};

}  // namespace

std::unique_ptr<Study> makeSuiteStudy() { return std::make_unique<Suite>(); }

}  // namespace skillspace::experiments
