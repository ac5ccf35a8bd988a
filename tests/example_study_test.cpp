// The minimal example study of experiments/README.md ("Adding a study"), compiled and run: one unit per
// seed on the shared runner (experiments/unit_runner.h). If this file stops compiling or passing, the
// README's example is wrong too.
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include "agent/trainer.h"
#include "dynamics/point_mass.h"
#include "experiments/study.h"
#include "experiments/unit_runner.h"
#include "reports/atomic_file.h"
#include "reports/csv.h"

namespace fs = std::filesystem;

namespace skillspace::experiments {
namespace {

struct ReachConfig {
  std::string study = "reach";
  std::vector<int> seeds = {0};
  int env_steps = 5000, eval_period = 1000;
  dynamics::PointMassConfig env;
  agent::LearnerConfig learner;
  template <class V>
  void visit(V& v) {
    v.field("study", study, {"reach"});
    v.field("seeds", seeds, 0, 1000000);
    v.field("env_steps", env_steps, 1, 100000000);
    v.field("eval_period", eval_period, 1, 100000000);
    v.section("env", env);
    v.section("learner", learner);
  }
  void validate() const {}
};

class Reach final : public ConfiguredStudy<ReachConfig> {
 public:
  std::string name() const override { return "reach"; }
  std::string description() const override { return "train on the point mass, record the return"; }
  void run(RunContext& ctx) override {
    const auto& c = config();
    const CsvSchema schema = {{"returns.csv", {"study", "seed", "env_steps", "return"}}};
    std::vector<UnitSpec> units;
    for (int seed : ctx.seeds) units.push_back({"seed" + std::to_string(seed), seed, c.env_steps});
    UnitRunner runner(ctx, name(), schema, resolvedConfig(), units);
    runner.run([&](Unit& unit) {
      dynamics::PointMass env(c.env), eval_env(c.env);
      agent::Trainer trainer(env.spec(), unit.learnerConfig(c.learner), unit.seed());
      Rng eval_rng(unit.seed());
      auto evaluate = [&](std::int64_t steps) {
        const double r = trainer.runEpisode(eval_env, 0, eval_rng).episode_return;
        unit.rows().row("returns.csv", {name(), (long long)unit.seed(), (long long)steps, r});
      };
      trainInChunks(unit, trainer, env, eval_rng, {c.env_steps, c.eval_period, {}, evaluate});
    });
    runner.writeCsvs();
    for (const auto& f : report(ctx.dir, *ctx.log)) ctx.outputs.push_back(f);
  }
  std::vector<std::string> report(const fs::path& dir, std::ostream&) override {
    const auto t = reports::readCsv(dir / "returns.csv");  // columns by name: t.column("return")
    reports::writeFileAtomic(dir / "summary.md", "# reach\n\n" + std::to_string(t.rows.size()) + " evaluations\n");
    return {"summary.md"};
  }
};

TEST(ExampleStudy, TheReadmesMinimalStudyRunsOnTheSharedRunner) {
  const fs::path dir = fs::temp_directory_path() / "skillspace_example_study";
  fs::remove_all(dir);
  fs::create_directories(dir);
  Reach study;
  study.configure(parseToml(
      "study = \"reach\"\nseeds = [0, 1]\nenv_steps = 300\neval_period = 100\n"
      "[learner.trainer]\nwarmup_steps = 50\n",
      "test"));
  reports::RunManifest m;
  m.study = "reach";
  RunContext ctx;
  ctx.seeds = study.seeds();
  ctx.jobs = 2;
  ctx.quiet = true;
  std::ostringstream log;
  ctx.log = &log;
  runInDirectory(study, dir, m, ctx);
  EXPECT_EQ(m.status, "success");
  const auto t = reports::readCsv(dir / "returns.csv");
  ASSERT_EQ(t.rows.size(), 6u);  // 2 seeds × boundaries 100, 200, 300, in unit order
  EXPECT_EQ(t.rows[0][t.column("seed")], "0");
  EXPECT_EQ(t.rows[3][t.column("seed")], "1");
  EXPECT_EQ(t.rows[2][t.column("env_steps")], "300");
  EXPECT_FALSE(fs::exists(dir / "units")) << "checkpoints are removed after success";
  EXPECT_NE(reports::readFile(dir / "manifest.json").find("\"status\": \"success\""), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace skillspace::experiments
