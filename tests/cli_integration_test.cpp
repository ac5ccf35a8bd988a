// The `skillspace` executable end to end: exit codes, messages, run directory contents; `run --resume`
// (experiments/unit_runner.h: a run stopped after N unit checkpoints by the testing hook
// SKILLSPACE_STOP_AFTER_CHECKPOINTS, exit code 3, as if killed, and resumed writes the same CSV bytes as a
// straight run); `report` over batch outputs (experiments/aggregate_runs.h: OUT/seed-<s>/ runs aggregated
// into OUT, a sweep's OUT/<combination>/seed-<s>/ runs into OUT/sweep.md); `run --jobs N` (units in worker
// threads) writes the same bytes as --jobs 1, straight or stopped and resumed.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>
#include <csignal>
#include <cstdlib>
#include <sys/wait.h>
#include <unistd.h>

#include "agent/mlp.h"
#include "reports/atomic_file.h"
#include "reports/run_directory.h"
#include "tests/cli_test_util.h"
#include "reports/csv.h"

namespace fs = std::filesystem;
using skillspace::reports::readCsv;
using skillspace::reports::readFile;

namespace {

using Result = skillspace::testing::CliResult;

using skillspace::testing::runSkillspace;

fs::path tempDir(const std::string& name) { return skillspace::testing::freshTempDir("skillspace_cli", name); }

const char* kTiny = " --set episodes=3 --set 'task_sets=[\"multigoal\", \"sequence\"]' --quiet";

std::string stopAfter(int n) { return "SKILLSPACE_STOP_AFTER_CHECKPOINTS=" + std::to_string(n); }

// Three evaluation boundaries per run: checkpoints at 100 and 200 steps, then done.
const std::string kMultigoalBudget =
    " --quiet --set env_steps=300 --set eval_period=100 --set eval_episodes=1 --set eval_rollouts=2"
    " --set learner.trainer.warmup_steps=50 --set learner.trainer.metrics_period=20";
// Two variants x two seeds: four units.
const std::string kMultigoal = "multigoal --seeds 0-1" + kMultigoalBudget;
const char* kMultigoalCsvs[] = {"returns.csv", "kl.csv", "inference_error.csv", "trajectories.csv", "coverage.csv"};

// training.csv without its wall_time_s column (the one column that is not reproducible).
std::string trainingWithoutWallTime(const fs::path& dir) {
  const auto t = readCsv(dir / "training.csv");
  const std::size_t wall = t.column("wall_time_s");
  std::string s;
  for (const auto& row : t.rows)
    for (std::size_t i = 0; i < row.size(); ++i)
      if (i != wall) s += row[i] + (i + 1 == row.size() ? "\n" : ",");
  return s;
}

void expectSameRun(const fs::path& straight, const fs::path& resumed) {
  for (const char* f : kMultigoalCsvs) EXPECT_EQ(readFile(straight / f), readFile(resumed / f)) << f;
  EXPECT_EQ(trainingWithoutWallTime(straight), trainingWithoutWallTime(resumed));
  EXPECT_EQ(readFile(straight / "summary.md"), readFile(resumed / "summary.md"));
}

// The first unit file (sorted) in dir/units.
fs::path firstUnitCheckpoint(const fs::path& dir) {
  fs::path first;
  for (const auto& e : fs::directory_iterator(dir / "units"))
    if (e.path().extension() == ".ckpt" && (first.empty() || e.path() < first)) first = e.path();
  return first;
}

// Two pre-trainings (embedding, task-id) x (checkpoints at 100, 200 and done), then 2 tasks x 3 transfers
// (embedding, task-id: a checkpoint at 100 low-level steps and done; nlopt-search: done).
const std::string kTransferTiny =
    "pointmass-transfer --seeds 0 --quiet --set pretrain_steps=300 --set checkpoint_period=100"
    " --set pretrain.trainer.warmup_steps=100 --set transfer.env_steps=200 --set transfer.eval_period=100"
    " --set transfer.eval_episodes=1 --set transfer.learner.trainer.warmup_steps=50"
    " --set transfer.nlopt_search.budget_episodes=4 --set transfer.nlopt_search.episodes_per_candidate=1"
    " --set transfer.nlopt_search.fresh_episodes=1 --set 'methods=[\"embedding\", \"task-id\", \"nlopt-search\"]'";
const char* kTransferFiles[] = {"transfer.csv", "pretrain.csv", "z_trace.csv", "nlopt_search.csv", "summary.md",
                                "checkpoints/embedding-seed0.ckpt", "checkpoints/task-id-seed0.ckpt"};

int manifestJobs(const fs::path& dir) { return nlohmann::json::parse(readFile(dir / "manifest.json")).at("jobs"); }

const std::string kRandom = "run pointmass-random --quiet --set episodes=3 --set 'task_sets=[\"multigoal\", \"two-goal\"]'";

// Runs `run` for one seed into out/seed-<s>, as run_seeds.sh does.
void runSeed(const std::string& run, const fs::path& out, int seed, const std::string& extra = "") {
  const fs::path dir = out / ("seed-" + std::to_string(seed));
  const Result r = runSkillspace(run + " --seeds " + std::to_string(seed) + " --out " + dir.string() + extra);
  ASSERT_EQ(r.code, 0) << r.output;
}

}  // namespace

TEST(Cli, ListShowsTheStudies) {
  const Result r = runSkillspace("list");
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("pointmass-random"), std::string::npos);
}

TEST(Cli, VersionAndHelpExitZero) {
  EXPECT_EQ(runSkillspace("--version").code, 0);
  EXPECT_EQ(runSkillspace("--help").code, 0);
  EXPECT_EQ(runSkillspace("run --help").code, 0);
  EXPECT_NE(runSkillspace("run --help").output.find("--seeds"), std::string::npos);
}

TEST(Cli, RunWritesConfigManifestAndEpisodes) {
  const fs::path d = tempDir("run");
  const Result r = runSkillspace("run pointmass-random --out " + d.string() + " --seeds 0-1" + kTiny);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(d / "config.toml"));
  EXPECT_TRUE(fs::exists(d / "manifest.json"));
  EXPECT_TRUE(fs::exists(d / "summary.md"));
  const auto t = skillspace::reports::readCsv(d / "episodes.csv");
  EXPECT_EQ(t.header, (std::vector<std::string>{"study", "variant", "seed", "episode", "task", "return", "length"}));
  EXPECT_EQ(t.rows.size(), 2u * 2u * 3u);  // seeds x task sets x episodes
  const std::string manifest = skillspace::reports::readFile(d / "manifest.json");
  EXPECT_NE(manifest.find("\"status\": \"success\""), std::string::npos) << manifest;
  fs::remove_all(d);
}

TEST(Cli, ResolvedConfigRepeatsTheRunExactly) {
  const fs::path d = tempDir("repeat"), e = tempDir("repeat2");
  ASSERT_EQ(runSkillspace("run pointmass-random --out " + d.string() + kTiny).code, 0);
  const Result r = runSkillspace("run " + (d / "config.toml").string() + " --out " + e.string() + " --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(skillspace::reports::readFile(d / "episodes.csv"), skillspace::reports::readFile(e / "episodes.csv"));
  fs::remove_all(d);
  fs::remove_all(e);
}

TEST(Cli, RefusesToOverwriteARunUnlessForced) {
  const fs::path d = tempDir("force");
  ASSERT_EQ(runSkillspace("run pointmass-random --out " + d.string() + kTiny).code, 0);
  const std::string before = skillspace::reports::readFile(d / "episodes.csv");
  const Result r = runSkillspace("run pointmass-random --out " + d.string() + kTiny);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--force"), std::string::npos) << r.output;
  EXPECT_EQ(skillspace::reports::readFile(d / "episodes.csv"), before);
  EXPECT_EQ(runSkillspace("run pointmass-random --force --out " + d.string() + kTiny).code, 0);
  fs::remove_all(d);
}

TEST(Cli, UnknownConfigKeyExitsTwoNamingTheKey) {
  const fs::path d = tempDir("unknown");
  fs::create_directories(d);
  std::ofstream(d / "bad.toml") << "study = \"pointmass-random\"\n[env]\nmas = 1.0\n";
  const Result r = runSkillspace("run " + (d / "bad.toml").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("unknown key env.mas"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(d / "out" / "manifest.json"));
  fs::remove_all(d);
}

TEST(Cli, BadInputsExitTwoWithAMessage) {
  struct Case { std::string args, needle; };
  for (const Case& c : {Case{"run no-such-study --quiet", "unknown study"},
                        Case{"run pointmass-random --quiet --seeds 3-1", "--seeds"},
                        Case{"run pointmass-random --quiet --set env.mass=abc", "env.mass must be a number"},
                        Case{"run pointmass-random --quiet --set episodes=0", "episodes must be an integer in [1"},
                        Case{"run /nonexistent/x.toml", "does not exist"},
                        Case{"run pointmass-random --threads 0", "threads"},
                        Case{"run multigoal --quiet --jobs=-1", "--jobs \"-1\": expected an integer in [0, 1024]"},
                        Case{"run multigoal --quiet --jobs -1", "--jobs"},
                        Case{"run multigoal --quiet --jobs two", "--jobs \"two\": expected an integer"},
                        Case{"run multigoal --quiet --jobs 2000", "--jobs \"2000\""},
                        Case{"frobnicate", ""},
                        Case{"report /nonexistent", "not a run directory"},
                        Case{"bench no-such-bench", "unknown benchmark"},
                        Case{"run two-goal --quiet --set probe_rollouts=1000 --set env.horizon=10000",
                             "probe_rollouts x tasks x env.horizon must be at most 10000000 transitions, got 20000000"},
                        Case{"run two-goal --quiet --set 'probe_fit_set=\"all\"'", "probe_fit_set must be one of"},
                        Case{"run two-goal --quiet --set learner.inference.recent_transitions=-1",
                             "inference.recent_transitions must be an integer in [0, 100000000], got -1"},
                        Case{"run multigoal --quiet --set learner.policy.cond_init_scale=-1",
                             "learner.policy.cond_init_scale must be a number in [0, 100], got -1"}}) {
    const Result r = runSkillspace(c.args);
    EXPECT_EQ(r.code, 2) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.needle), std::string::npos) << c.args << "\n" << r.output;
  }
}

TEST(Cli, CorruptConfigFileExitsTwo) {
  const fs::path d = tempDir("corrupt");
  fs::create_directories(d);
  std::ofstream(d / "c.toml") << "study = \"pointmass-random\"\nepisodes = [\n";
  const Result r = runSkillspace("run " + (d / "c.toml").string() + " --out " + (d / "o").string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("invalid TOML"), std::string::npos) << r.output;
  fs::remove_all(d);
}

TEST(Cli, ReportRegeneratesTheSameSummary) {
  const fs::path d = tempDir("report");
  ASSERT_EQ(runSkillspace("run pointmass-random --out " + d.string() + kTiny).code, 0);
  const std::string before = skillspace::reports::readFile(d / "summary.md");
  fs::remove(d / "summary.md");
  const Result r = runSkillspace("report " + d.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(skillspace::reports::readFile(d / "summary.md"), before);
  fs::remove_all(d);
}

TEST(Studies, EachDidacticStudyRunsAtATinyBudgetWithTheDocumentedColumns) {
  const char* tiny =
      " --seeds 0 --quiet --set env_steps=300 --set eval_period=300 --set eval_episodes=1 --set eval_rollouts=2"
      " --set learner.trainer.warmup_steps=100 --set learner.trainer.metrics_period=20";
  const std::vector<std::pair<std::string, std::vector<std::string>>> files = {
      {"returns.csv", {"study", "variant", "seed", "env_steps", "task", "return_mean", "return_std"}},
      {"kl.csv", {"study", "variant", "seed", "update", "task_i", "task_j", "kl"}},
      {"inference_error.csv", {"study", "variant", "seed", "task", "rollout", "step", "abs_error", "abs_error_scaled"}},
      {"evaluation.csv", {"study", "variant", "seed", "env_steps", "task", "distinct_z", "goals_covered"}},
      {"coverage.csv", {"study", "variant", "seed", "goal", "fraction"}},
      {"trajectories.csv", {"study", "variant", "seed", "task", "rollout", "z0", "z1", "z2", "t", "x", "y"}}};
  for (const std::string study : {"multigoal", "duplicate-tasks", "two-goal"}) {
    auto expected = files;
    if (study == "multigoal")  // its z has 2 dimensions (experiments/configs/multigoal.toml), the others' 3
      expected.back().second = {"study", "variant", "seed", "task", "rollout", "z0", "z1", "t", "x", "y"};
    const fs::path d = tempDir("study_" + study);
    const Result r = runSkillspace("run " + study + " --out " + d.string() + tiny);
    ASSERT_EQ(r.code, 0) << study << "\n" << r.output;
    for (const auto& [file, header] : expected) {
      const auto t = skillspace::reports::readCsv(d / file);
      EXPECT_EQ(t.header, header) << study << " " << file;
      if (file != "kl.csv" || study != "multigoal") {
        EXPECT_FALSE(t.rows.empty()) << study << " " << file;
      }
    }
    const std::string before = skillspace::reports::readFile(d / "summary.md");
    // multigoal's summary says where each Bernoulli code's rollouts end, one row per seed
    EXPECT_EQ(before.find("## Where each code goes (bernoulli)") != std::string::npos, study == "multigoal") << study;
    if (study == "two-goal") {
      // the task-mean predictor's row counts, per variant, the seeds whose mean σ-scaled error is below √(2/π)
      const auto ie = skillspace::reports::readCsv(d / "inference_error.csv");
      std::string counts = "0.798";
      for (const std::string v : {"regularized", "unregularized"}) {
        double sum = 0;
        int n = 0;
        for (const auto& row : ie.rows)
          if (row[ie.column("variant")] == v) sum += std::stod(row[ie.column("abs_error_scaled")]), ++n;
        ASSERT_GT(n, 0) << v;
        counts += "; " + v + (sum / n < std::sqrt(2.0 / M_PI) ? " 1 of 1" : " 0 of 1");
      }
      EXPECT_NE(before.find("knows only the task's mean μ_t, √(2/π); seeds below it | – | – | " + counts + " | 1 |"),
                std::string::npos)
          << counts << "\n" << before;
    }
    fs::remove(d / "summary.md");
    ASSERT_EQ(runSkillspace("report " + d.string()).code, 0);
    EXPECT_EQ(skillspace::reports::readFile(d / "summary.md"), before) << study;
    fs::remove_all(d);
  }
}

TEST(Studies, TwoGoalsFreshQProbeScoresBothQsOnTheSameStepsAndLeavesTheRunsOtherFilesAsTheyWere) {
  // probe_rollouts > 0 adds inference_probe.csv (the fresh q and the learner's q on the same held-out steps) and
  // its summary rows; it runs after the final rollouts on its own RNG streams, so every other CSV is unchanged.
  const std::string tiny =
      " --seeds 0 --quiet --set env_steps=300 --set eval_period=300 --set eval_episodes=1 --set eval_rollouts=2"
      " --set learner.trainer.warmup_steps=100 --set learner.trainer.metrics_period=20";
  const fs::path plain = tempDir("probe_off"), probed = tempDir("probe_on");
  ASSERT_EQ(runSkillspace("run two-goal --out " + plain.string() + tiny).code, 0);
  const Result r = runSkillspace("run two-goal --out " + probed.string() + tiny +
                                 " --set probe_rollouts=3 --set probe_updates=20");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_FALSE(fs::exists(plain / "inference_probe.csv"));
  for (const char* f : {"returns.csv", "kl.csv", "inference_error.csv", "trajectories.csv", "coverage.csv",
                        "evaluation.csv", "embedding.csv"})
    EXPECT_EQ(skillspace::reports::readFile(probed / f), skillspace::reports::readFile(plain / f)) << f;
  const auto t = skillspace::reports::readCsv(probed / "inference_probe.csv");
  ASSERT_EQ(t.header, (std::vector<std::string>{"study", "variant", "seed", "task", "rollout", "step", "q", "abs_error",
                                                "abs_error_scaled"}));
  std::map<std::string, std::set<std::string>> steps;  // q -> "variant task rollout step"
  std::map<std::string, std::pair<double, int>> fresh_scaled;  // variant -> (sum, n)
  for (const auto& row : t.rows) {
    const std::string& q = row[t.column("q")];
    ASSERT_TRUE(q == "fresh" || q == "learner") << q;
    steps[q].insert(row[t.column("variant")] + " " + row[t.column("task")] + " " + row[t.column("rollout")] + " " +
                    row[t.column("step")]);
    if (q == "fresh") {
      auto& a = fresh_scaled[row[t.column("variant")]];
      a.first += std::stod(row[t.column("abs_error_scaled")]);
      a.second += 1;
    }
  }
  EXPECT_FALSE(steps["fresh"].empty());
  EXPECT_EQ(steps["fresh"], steps["learner"]);
  EXPECT_EQ(steps["fresh"].size(), t.rows.size() / 2);
  // 2 variants x 2 tasks x eval_rollouts 2 rollouts
  std::set<std::string> rollouts;
  for (const auto& k : steps["fresh"]) rollouts.insert(k.substr(0, k.rfind(' ')));
  EXPECT_EQ(rollouts.size(), 8u);
  const std::string md = skillspace::reports::readFile(probed / "summary.md");
  for (const std::string v : {"regularized", "unregularized"}) {
    ASSERT_GT(fresh_scaled[v].second, 0) << v;
    const bool below = fresh_scaled[v].first / fresh_scaled[v].second < std::sqrt(2.0 / M_PI);
    const std::size_t at = md.find("fitted afresh to 3 rollouts per task of the final policy, on held-out rollouts "
                                   "with sampled actions | " + v + " | – | ");
    ASSERT_NE(at, std::string::npos) << md;
    const std::string row = md.substr(at);
    EXPECT_NE(row.substr(0, row.find('\n')).find(std::string("below √(2/π) in ") + (below ? "1" : "0") + " of 1"),
              std::string::npos)
        << row;
  }
  EXPECT_NE(md.find("probe: paired difference regularized − unregularized, a q fitted afresh"), std::string::npos) << md;
  EXPECT_EQ(skillspace::reports::readFile(plain / "summary.md").find("probe:"), std::string::npos);
  // The probe's other settings: the same run with `set`, its fresh rows counted where they differ from the
  // default probe's; `learner_rows_stay`: its learner rows equal the default probe's, value for value.
  auto probeVariant = [&](const std::string& name, const std::string& set, bool learner_rows_stay,
                          const std::string& summary_text) {
    const fs::path dir = tempDir("probe_" + name);
    const Result rv = runSkillspace("run two-goal --out " + dir.string() + tiny +
                                    " --set probe_rollouts=3 --set probe_updates=20 --set '" + set + "'");
    ASSERT_EQ(rv.code, 0) << name << "\n" << rv.output;
    const auto tv = skillspace::reports::readCsv(dir / "inference_probe.csv");
    ASSERT_EQ(tv.rows.size(), t.rows.size()) << name;
    int fresh_differs = 0;
    for (std::size_t i = 0; i < t.rows.size(); ++i) {
      if (t.rows[i][t.column("q")] == "fresh") {
        fresh_differs += tv.rows[i] != t.rows[i];
      } else if (learner_rows_stay) {
        EXPECT_EQ(tv.rows[i], t.rows[i]) << name << " " << i;
      }
    }
    EXPECT_GT(fresh_differs, 0) << name;
    EXPECT_NE(skillspace::reports::readFile(dir / "summary.md").find(summary_text), std::string::npos) << name;
    fs::remove_all(dir);
  };
  // probe_q_input = "states": the fresh q reads s^H alone on the same held-out rollouts
  probeVariant("states", "probe_q_input=\"states\"", true, "a q on s^H alone fitted afresh");
  // probe_fit_set = "replay": fitted to the learner's final replay; its held-out rollouts are drawn after the fit
  // on the same stream, so they (and the learner's rows) differ from the default probe's
  probeVariant("replay", "probe_fit_set=\"replay\"", false, "fitted afresh to the learner's final replay");
  fs::remove_all(plain);
  fs::remove_all(probed);
}

TEST(Studies, PointMassTransferRunsAtATinyBudgetWithTheDocumentedColumns) {
  const fs::path d = tempDir("study_transfer");
  const Result r = runSkillspace(
      "run pointmass-transfer --out " + d.string() +
      " --seeds 0 --quiet --set pretrain_steps=300 --set pretrain.trainer.warmup_steps=100 --set transfer.env_steps=200"
      " --set transfer.eval_period=100 --set transfer.eval_episodes=1 --set transfer.learner.trainer.warmup_steps=50"
      " --set transfer.nlopt_search.budget_episodes=4 --set transfer.nlopt_search.episodes_per_candidate=1"
      " --set transfer.nlopt_search.fresh_episodes=1");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto t = skillspace::reports::readCsv(d / "transfer.csv");
  EXPECT_EQ(t.header, (std::vector<std::string>{"study", "task", "method", "seed", "env_steps", "return_mean"}));
  std::set<std::string> methods;
  for (const auto& row : t.rows) methods.insert(row[2]);
  EXPECT_EQ(methods, (std::set<std::string>{"embedding", "no-kl", "task-id", "flat", "nlopt-search"}));
  EXPECT_FALSE(skillspace::reports::readCsv(d / "nlopt_search.csv").rows.empty());
  EXPECT_FALSE(skillspace::reports::readCsv(d / "z_trace.csv").rows.empty());
  const std::string before = skillspace::reports::readFile(d / "summary.md");
  fs::remove(d / "summary.md");
  ASSERT_EQ(runSkillspace("report " + d.string()).code, 0);
  EXPECT_EQ(skillspace::reports::readFile(d / "summary.md"), before);
  fs::remove_all(d);
}

TEST(Resume, AStoppedAndResumedMultigoalRunWritesTheSameCsvBytesAsAStraightRun) {
  const fs::path straight = tempDir("straight"), resumed = tempDir("resumed");
  ASSERT_EQ(runSkillspace("run " + kMultigoal + " --out " + straight.string()).code, 0);
  EXPECT_FALSE(fs::exists(straight / "units")) << "units/ is removed after success";

  // Stop in the first unit (after its checkpoint at 200 steps) ...
  Result r = runSkillspace("run " + kMultigoal + " --out " + resumed.string(), stopAfter(2));
  ASSERT_EQ(r.code, 3) << r.output;
  EXPECT_NE(readFile(resumed / "manifest.json").find("\"status\": \"running\""), std::string::npos);
  EXPECT_FALSE(fs::exists(resumed / "returns.csv")) << "CSVs are written only at the end";
  // ... then, resumed, stop in the second unit (its done mark, then the second's 100 and 200 steps) ...
  r = runSkillspace("run --resume " + resumed.string() + " --quiet", stopAfter(3));
  ASSERT_EQ(r.code, 3) << r.output;
  // ... and finish.
  r = runSkillspace("run --resume " + resumed.string() + " --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  expectSameRun(straight, resumed);
  EXPECT_FALSE(fs::exists(resumed / "units"));
  const std::string manifest = readFile(resumed / "manifest.json");
  EXPECT_NE(manifest.find("\"status\": \"success\""), std::string::npos) << manifest;
  EXPECT_NE(manifest.find("\"resumed\": ["), std::string::npos) << manifest;
  EXPECT_EQ(nlohmann::json::parse(manifest).at("resumed").size(), 2u) << manifest;
  fs::remove_all(straight);
  fs::remove_all(resumed);
}

TEST(Resume, ARunKilledWithSigkillAfterItsFirstCheckpointResumesToTheSameCsvBytes) {
  const std::string run = "run multigoal --seeds 0 --set 'variants=[\"gaussian\"]'" + kMultigoalBudget +
                          " --set env_steps=1000 --set eval_period=100";
  const fs::path straight = tempDir("kill_straight"), killed = tempDir("killed");
  ASSERT_EQ(runSkillspace(run + " --out " + straight.string()).code, 0);
  const fs::path pid_file = killed.string() + ".pid";
  fs::create_directories(killed);
  ASSERT_EQ(std::system((std::string(SKILLSPACE_BINARY) + " " + run + " --out " + killed.string() +
                         " >/dev/null 2>&1 & echo $! > " + pid_file.string()).c_str()), 0);
  const pid_t pid = std::stoi(readFile(pid_file));
  const fs::path unit = killed / "units" / "gaussian-seed0.ckpt";
  for (int i = 0; i < 20000 && !fs::exists(unit); ++i) ::usleep(500);
  ASSERT_TRUE(fs::exists(unit)) << "no checkpoint within 10 s";
  ::kill(pid, SIGKILL);
  for (int i = 0; i < 5000 && ::kill(pid, 0) == 0; ++i) ::usleep(1000);  // gone (or a zombie for init to reap)
  EXPECT_FALSE(fs::exists(killed / "returns.csv")) << "killed before the end";
  const Result r = runSkillspace("run --resume " + killed.string() + " --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  expectSameRun(straight, killed);
  fs::remove_all(straight);
  fs::remove_all(killed);
  fs::remove(pid_file);
}

TEST(Resume, AStoppedAndResumedPointMassTransferRunWritesTheSameCsvBytes) {
  const std::string tiny = kTransferTiny;
  const fs::path straight = tempDir("pt_straight"), resumed = tempDir("pt_resumed");
  ASSERT_EQ(runSkillspace("run " + tiny + " --out " + straight.string()).code, 0);
  // Two pre-trainings (embedding, task-id) x (checkpoints at 100, 200 and done), then 2 tasks x 3 transfers
  // (2 + 2 + 1 checkpoints per task). Stop in the second pre-training; then after the last transfer, before
  // the CSVs (its done mark, then 10 of the transfers); then finish.
  ASSERT_EQ(runSkillspace("run " + tiny + " --out " + resumed.string(), stopAfter(5)).code, 3);
  // A corrupt pre-trained learner (checkpoints/) is refused before anything is written.
  const fs::path learner = resumed / "checkpoints" / "embedding-seed0.ckpt";
  const std::string good = readFile(learner), manifest = readFile(resumed / "manifest.json");
  std::string bad = good;
  bad[bad.size() / 2] ^= 0x01;
  skillspace::reports::writeFileAtomic(learner, bad);
  const Result refused = runSkillspace("run --resume " + resumed.string());
  EXPECT_EQ(refused.code, 2) << refused.output;
  EXPECT_NE(refused.output.find(learner.string()), std::string::npos) << refused.output;
  EXPECT_EQ(readFile(resumed / "manifest.json"), manifest);
  skillspace::reports::writeFileAtomic(learner, good);
  ASSERT_EQ(runSkillspace("run --resume " + resumed.string() + " --quiet", stopAfter(11)).code, 3);
  EXPECT_FALSE(fs::exists(resumed / "transfer.csv"));
  const Result r = runSkillspace("run --resume " + resumed.string() + " --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  for (const char* f : kTransferFiles) EXPECT_EQ(readFile(straight / f), readFile(resumed / f)) << f;
  fs::remove_all(straight);
  fs::remove_all(resumed);
}

// Runs `run` with --jobs 1 and --jobs 2 and hands both directories to `compare`; the manifests record the
// jobs and list the same outputs.
static void expectSameOutputWithTwoJobs(const std::string& run, const std::string& name,
                                        const std::function<void(const fs::path&, const fs::path&)>& compare) {
  const fs::path one = tempDir(name + "_jobs1"), two = tempDir(name + "_jobs2");
  ASSERT_EQ(runSkillspace("run " + run + " --jobs 1 --out " + one.string()).code, 0);
  const Result r = runSkillspace("run " + run + " --jobs 2 --out " + two.string());
  ASSERT_EQ(r.code, 0) << r.output;
  compare(one, two);
  EXPECT_EQ(manifestJobs(one), 1);
  EXPECT_EQ(manifestJobs(two), 2);
  const auto outputs = [](const fs::path& d) { return nlohmann::json::parse(readFile(d / "manifest.json")).at("outputs"); };
  EXPECT_EQ(outputs(one), outputs(two));
  fs::remove_all(one);
  fs::remove_all(two);
}

TEST(Jobs, MultigoalWithTwoJobsWritesTheSameBytesAsWithOne) {
  expectSameOutputWithTwoJobs(kMultigoal, "multigoal", expectSameRun);
}

TEST(Jobs, PointMassTransferWithTwoJobsWritesTheSameBytesAsWithOne) {
  expectSameOutputWithTwoJobs(kTransferTiny, "transfer", [](const fs::path& one, const fs::path& two) {
    for (const char* f : kTransferFiles) EXPECT_EQ(readFile(one / f), readFile(two / f)) << f;
  });
}

TEST(Jobs, ARunWithTwoJobsStoppedAndResumedWritesTheSameBytesAsAStraightOne) {
  const fs::path straight = tempDir("jobs_straight"), resumed = tempDir("jobs_resumed");
  ASSERT_EQ(runSkillspace("run " + kMultigoal + " --out " + straight.string()).code, 0);
  // Four units of three checkpoints each: stop after 3 (two units running at once), resume with another
  // --jobs and stop again, then finish with --jobs 0 (one per hardware thread).
  Result r = runSkillspace("run " + kMultigoal + " --jobs 2 --out " + resumed.string(), stopAfter(3));
  ASSERT_EQ(r.code, 3) << r.output;
  EXPECT_FALSE(fs::exists(resumed / "returns.csv"));
  EXPECT_EQ(manifestJobs(resumed), 2);
  r = runSkillspace("run --resume " + resumed.string() + " --quiet --jobs 1", stopAfter(4));
  ASSERT_EQ(r.code, 3) << r.output;
  EXPECT_EQ(manifestJobs(resumed), 1);
  r = runSkillspace("run --resume " + resumed.string() + " --quiet --jobs 0");
  ASSERT_EQ(r.code, 0) << r.output;
  expectSameRun(straight, resumed);
  EXPECT_EQ(manifestJobs(resumed), static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  EXPECT_FALSE(fs::exists(resumed / "units"));
  fs::remove_all(straight);
  fs::remove_all(resumed);
}

TEST(Resume, TheDidacticSuiteKeepsAFinishedStudyAndContinuesAnUnfinishedOne) {
  // The suite runs each study on its default (long) config, so its directory is assembled by hand from
  // tiny runs: multigoal finished, two-goal stopped after one checkpoint.
  const fs::path suite = tempDir("suite"), straight = tempDir("suite_straight");
  fs::create_directories(suite);
  skillspace::reports::writeFileAtomic(suite / "config.toml",
                                       "study = \"didactic\"\nseeds = [0]\nstudies = [\"multigoal\", \"two-goal\"]\n");
  skillspace::reports::writeFileAtomic(suite / "manifest.json",
                                       "{\"study\": \"didactic\", \"seeds\": [0], \"threads\": 1, \"status\": \"running\"}\n");
  ASSERT_EQ(runSkillspace("run multigoal --seeds 0" + kMultigoalBudget + " --out " + (suite / "multigoal").string()).code, 0);
  const std::string two_goal = "two-goal --seeds 0" + kMultigoalBudget;
  ASSERT_EQ(runSkillspace("run " + two_goal + " --out " + (suite / "two-goal").string(), stopAfter(1)).code, 3);
  ASSERT_EQ(runSkillspace("run " + two_goal + " --out " + straight.string()).code, 0);
  const std::string multigoal_manifest = readFile(suite / "multigoal" / "manifest.json");
  // Temporaries a killed suite left: removed in a study's units/; kept in a study another process holds.
  const fs::path left = suite / "two-goal" / "units" / ".skillspace-Sub00001.tmp";
  const fs::path held = suite / "multigoal" / ".skillspace-Sub00002.tmp";
  skillspace::reports::writeFileAtomic(left, "half a checkpoint");
  skillspace::reports::writeFileAtomic(held, "another process's");

  Result r;
  {
    const skillspace::reports::RunLock other(suite / "multigoal");  // as if `run --resume` of it were running
    r = runSkillspace("run --resume " + suite.string());
  }
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_FALSE(fs::exists(left));
  EXPECT_NE(r.output.find("removed " + left.string()), std::string::npos) << r.output;
  EXPECT_EQ(readFile(held), "another process's");
  fs::remove(held);
  EXPECT_NE(r.output.find("multigoal: already complete"), std::string::npos) << r.output;
  EXPECT_EQ(readFile(suite / "multigoal" / "manifest.json"), multigoal_manifest);
  expectSameRun(straight, suite / "two-goal");
  const std::string sub = readFile(suite / "two-goal" / "manifest.json");
  EXPECT_NE(sub.find("\"status\": \"success\""), std::string::npos) << sub;
  EXPECT_NE(sub.find("\"resumed\""), std::string::npos) << sub;
  EXPECT_FALSE(fs::exists(suite / "two-goal" / "units"));
  const std::string summary = readFile(suite / "summary.md");
  EXPECT_NE(summary.find("## multigoal"), std::string::npos);
  EXPECT_NE(summary.find("## two-goal"), std::string::npos);
  fs::remove_all(suite);
  fs::remove_all(straight);
}

// With --jobs 2 the suite runs its unfinished studies side by side, sharing two unit slots
// (experiments/study.h, JobSlots): each study gives the same run as on its own, and every log line comes
// out whole (no line of one study broken by another's).
TEST(Resume, TheSuiteRunsItsStudiesSideBySideWithTheSameResults) {
  const fs::path suite = tempDir("suite_side"), mg = tempDir("suite_side_mg"), tg = tempDir("suite_side_tg");
  fs::create_directories(suite);
  skillspace::reports::writeFileAtomic(suite / "config.toml",
                                       "study = \"didactic\"\nseeds = [0, 1]\nstudies = [\"multigoal\", \"two-goal\"]\n");
  skillspace::reports::writeFileAtomic(suite / "manifest.json",
                                       "{\"study\": \"didactic\", \"seeds\": [0, 1], \"threads\": 1, \"status\": \"running\"}\n");
  for (const auto& [study, straight] : {std::pair{std::string("multigoal"), mg}, std::pair{std::string("two-goal"), tg}}) {
    const std::string run = "run " + study + " --seeds 0-1" + kMultigoalBudget;
    ASSERT_EQ(runSkillspace(run + " --out " + (suite / study).string(), stopAfter(1)).code, 3);
    ASSERT_EQ(runSkillspace(run + " --out " + straight.string()).code, 0);
  }
  const Result r = runSkillspace("run --resume " + suite.string() + " --jobs 2");
  ASSERT_EQ(r.code, 0) << r.output;
  expectSameRun(mg, suite / "multigoal");
  expectSameRun(tg, suite / "two-goal");
  // Every line is one study's or the suite's: it starts with a study's name (its progress and notes), or it
  // is the CLI's note on the build or the path of the suite's summary.
  std::istringstream lines(r.output);
  int lines_seen = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.empty()) continue;
    ++lines_seen;
    const bool known = line.rfind("multigoal", 0) == 0 || line.rfind("two-goal", 0) == 0 || line.rfind("didactic", 0) == 0 ||
                       line.rfind("skillspace: note:", 0) == 0 || line == (suite / "summary.md").string();
    EXPECT_TRUE(known) << "a broken or unknown line: \"" << line << "\" in\n" << r.output;
  }
  EXPECT_GE(lines_seen, 4) << r.output;  // at least each study's start and end lines
  fs::remove_all(suite);
  fs::remove_all(mg);
  fs::remove_all(tg);
}

// A study of the suite runs under the suite's provenance (experiments/unit_runner.h, runInDirectory), and
// one that fails says so in its own manifest as well as in the suite's.
TEST(Resume, ASuiteStudyCarriesTheSuiteProvenanceAndAFailedOneSaysFailed) {
  const fs::path suite = tempDir("suite_failed");
  fs::create_directories(suite);
  skillspace::reports::writeFileAtomic(suite / "config.toml", "study = \"didactic\"\nseeds = [0]\nstudies = [\"two-goal\"]\n");
  skillspace::reports::writeFileAtomic(
      suite / "manifest.json",
      "{\"study\": \"didactic\", \"seeds\": [0], \"threads\": 1, \"status\": \"running\", \"git_revision\": \"rev-of-suite\", "
      "\"hostname\": \"host-of-suite\", \"cpu_model\": \"cpu-of-suite\", \"command_line\": \"skillspace run didactic\"}\n");
  const std::string two_goal = "two-goal --seeds 0" + kMultigoalBudget;
  ASSERT_EQ(runSkillspace("run " + two_goal + " --out " + (suite / "two-goal").string(), stopAfter(1)).code, 3);
  // returns.csv cannot be written where a non-empty directory of that name stands: the study fails at its end
  fs::create_directories(suite / "two-goal" / "returns.csv" / "blocker");
  const Result r = runSkillspace("run --resume " + suite.string());
  EXPECT_EQ(r.code, 1) << r.output;
  const auto sub = nlohmann::json::parse(readFile(suite / "two-goal" / "manifest.json"));
  EXPECT_EQ(sub.at("status").get<std::string>().rfind("failed: ", 0), 0u) << sub.dump();
  EXPECT_EQ(sub.at("git_revision"), "rev-of-suite");
  EXPECT_EQ(sub.at("hostname"), "host-of-suite");
  EXPECT_EQ(sub.at("cpu_model"), "cpu-of-suite");
  EXPECT_NE(sub.at("command_line").get<std::string>().find("skillspace run didactic"), std::string::npos) << sub.dump();
  EXPECT_EQ(sub.at("resumed").size(), 1u);
  const auto top = nlohmann::json::parse(readFile(suite / "manifest.json"));
  EXPECT_EQ(top.at("status").get<std::string>().rfind("failed: ", 0), 0u) << top.dump();
  fs::remove_all(suite);
}

TEST(Resume, ACorruptCheckpointIsRefusedNamingTheFileAndLeftUntouched) {
  const fs::path d = tempDir("corrupt");
  ASSERT_EQ(runSkillspace("run " + kMultigoal + " --out " + d.string(), stopAfter(1)).code, 3);
  const fs::path ck = firstUnitCheckpoint(d);
  ASSERT_FALSE(ck.empty());
  std::string bytes = readFile(ck);
  bytes[bytes.size() / 2] ^= 0x10;
  skillspace::reports::writeFileAtomic(ck, bytes);
  const std::string manifest = readFile(d / "manifest.json");
  const Result r = runSkillspace("run --resume " + d.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(ck.string()), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("checksum"), std::string::npos) << r.output;
  EXPECT_EQ(readFile(ck), bytes);
  EXPECT_EQ(readFile(d / "manifest.json"), manifest) << "nothing is written on a refusal";

  // Truncated: refused the same way.
  skillspace::reports::writeFileAtomic(ck, bytes.substr(0, bytes.size() / 3));
  EXPECT_EQ(runSkillspace("run --resume " + d.string()).code, 2);
  EXPECT_EQ(readFile(ck).size(), bytes.size() / 3);
  fs::remove_all(d);
}

TEST(Resume, MissingDirectoriesAndChangedConfigsAreRefusedWithExitTwo) {
  const fs::path missing = tempDir("missing"), empty = tempDir("empty"), d = tempDir("args");
  Result r = runSkillspace("run --resume " + missing.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("no such directory"), std::string::npos) << r.output;
  fs::create_directories(empty);
  r = runSkillspace("run --resume " + empty.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("no config.toml"), std::string::npos) << r.output;

  ASSERT_EQ(runSkillspace("run " + kMultigoal + " --out " + d.string(), stopAfter(1)).code, 3);
  for (const std::string extra : {" --set env_steps=400", " --seeds 0", " --force", " --threads 2", " --out /tmp/x"}) {
    r = runSkillspace("run --resume " + d.string() + extra);
    EXPECT_EQ(r.code, 2) << extra << "\n" << r.output;
  }
  r = runSkillspace("run two-goal --resume " + d.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("holds a run of multigoal"), std::string::npos) << r.output;
  std::string config = readFile(d / "config.toml");
  config.replace(config.find("eval_episodes = 1\n"), 17, "eval_episodes = 2");
  skillspace::reports::writeFileAtomic(d / "config.toml", config);
  r = runSkillspace("run --resume " + d.string());
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("was written under another config"), std::string::npos) << r.output;
  r = runSkillspace("run");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.output.find("--resume"), std::string::npos) << r.output;
  fs::remove_all(empty);
  fs::remove_all(d);
}

TEST(Resume, AFinishedRunIsReportedCompleteAndNotRewritten) {
  const fs::path d = tempDir("finished");
  ASSERT_EQ(runSkillspace("run " + kMultigoal + " --out " + d.string()).code, 0);
  const std::string manifest = readFile(d / "manifest.json"), returns = readFile(d / "returns.csv");
  const auto mtime = fs::last_write_time(d / "returns.csv");
  const Result r = runSkillspace("run --resume " + d.string());
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("already complete"), std::string::npos) << r.output;
  EXPECT_EQ(readFile(d / "manifest.json"), manifest);
  EXPECT_EQ(readFile(d / "returns.csv"), returns);
  EXPECT_EQ(fs::last_write_time(d / "returns.csv"), mtime);
  fs::remove_all(d);
}

// A killed run can leave a PendingFile temporary beside a checkpoint or a CSV; --resume, holding the run lock,
// removes them (and says so) and nothing else.
TEST(Resume, TheTemporariesAKilledRunLeftAreRemovedAndTheUsersFilesKept) {
  const fs::path d = tempDir("leftovers");
  ASSERT_EQ(runSkillspace("run " + kMultigoal + " --out " + d.string(), stopAfter(2)).code, 3);
  ASSERT_TRUE(fs::is_directory(d / "units"));
  const fs::path top = d / ".skillspace-Left0001.tmp", unit = d / "units" / ".skillspace-Left0002.tmp";
  skillspace::reports::writeFileAtomic(top, "half a summary");
  skillspace::reports::writeFileAtomic(unit, "half a checkpoint");
  skillspace::reports::writeFileAtomic(d / "mine.tmp", "the user's");
  skillspace::reports::writeFileAtomic(d / "units" / ".skillspace-mine.tmp", "the user's too");
  const Result r = runSkillspace("run --resume " + d.string() + " --quiet", stopAfter(1));
  ASSERT_EQ(r.code, 3) << r.output;
  EXPECT_FALSE(fs::exists(top));
  EXPECT_FALSE(fs::exists(unit));
  EXPECT_NE(r.output.find("removed " + top.string()), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("removed " + unit.string()), std::string::npos) << r.output;
  EXPECT_EQ(readFile(d / "mine.tmp"), "the user's");
  EXPECT_EQ(readFile(d / "units" / ".skillspace-mine.tmp"), "the user's too");
  fs::remove_all(d);
}

TEST(Resume, ARunResumedWhereTheNumericsDifferSaysSoAndTheManifestKeepsTheStartingOnes) {
  const fs::path d = tempDir("numerics");
  ASSERT_EQ(runSkillspace("run " + kMultigoal + " --out " + d.string(), stopAfter(2)).code, 3);
  nlohmann::json manifest = nlohmann::json::parse(readFile(d / "manifest.json"));
  const std::string here = skillspace::agent::numericsDescription();
  EXPECT_EQ(manifest.at("numerics"), here);
  // As if the run had been started on a CPU with other vector instructions.
  const std::string elsewhere = "compiled for AVX-512+FMA; float GEMM: libxsmm JIT for spr";
  manifest["numerics"] = elsewhere;
  skillspace::reports::writeFileAtomic(d / "manifest.json", manifest.dump(2));
  Result r = runSkillspace("run --resume " + d.string() + " --quiet", stopAfter(1));
  ASSERT_EQ(r.code, 3) << r.output;
  EXPECT_NE(r.output.find("numerics were \"" + elsewhere + "\", here they are \"" + here + "\""), std::string::npos)
      << r.output;
  EXPECT_EQ(nlohmann::json::parse(readFile(d / "manifest.json")).at("numerics"), elsewhere);
  // Resumed where it was started: no such note.
  manifest = nlohmann::json::parse(readFile(d / "manifest.json"));
  manifest["numerics"] = here;
  skillspace::reports::writeFileAtomic(d / "manifest.json", manifest.dump(2));
  r = runSkillspace("run --resume " + d.string() + " --quiet");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(r.output.find("numerics were"), std::string::npos) << r.output;
  fs::remove_all(d);
}

TEST(ReportAggregate, SeedRunsAreConcatenatedAndSummarizedOverAllSeeds) {
  const fs::path out = tempDir("seeds");
  runSeed("run multigoal" + kMultigoalBudget, out, 0);
  runSeed("run multigoal" + kMultigoalBudget, out, 1);
  const Result r = runSkillspace("report " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;

  const auto all = readCsv(out / "returns.csv"), s0 = readCsv(out / "seed-0" / "returns.csv"),
             s1 = readCsv(out / "seed-1" / "returns.csv");
  EXPECT_EQ(all.header, s0.header);
  ASSERT_EQ(all.rows.size(), s0.rows.size() + s1.rows.size());
  EXPECT_EQ(all.rows.front(), s0.rows.front());
  EXPECT_EQ(all.rows.back(), s1.rows.back());
  const std::string summary = readFile(out / "summary.md");
  EXPECT_NE(summary.find("| bernoulli | – |"), std::string::npos) << summary;
  for (const auto& line : {"final evaluation return (mean over tasks) | bernoulli", "final evaluation return (mean over tasks) | gaussian"}) {
    const auto at = summary.find(line);
    ASSERT_NE(at, std::string::npos) << summary;
    const std::string row = summary.substr(at, summary.find('\n', at) - at);
    EXPECT_EQ(row.substr(row.size() - 5), "| 2 |") << row;  // n = 2 seeds
  }
  EXPECT_NE(readFile(out / "config.toml").find("\nseeds = [0, 1]\n"), std::string::npos) << readFile(out / "config.toml");
  const auto manifest = nlohmann::json::parse(readFile(out / "manifest.json"));
  EXPECT_EQ(manifest.at("aggregate_of"), nlohmann::json::array({"seed-0", "seed-1"}));
  EXPECT_EQ(manifest.at("seeds"), nlohmann::json::array({0, 1}));
  EXPECT_EQ(manifest.at("status"), "success");

  // Reporting again regenerates the same files from the seed-*/ runs.
  const std::string returns = readFile(out / "returns.csv");
  ASSERT_EQ(runSkillspace("report " + out.string()).code, 0);
  EXPECT_EQ(readFile(out / "summary.md"), summary);
  EXPECT_EQ(readFile(out / "returns.csv"), returns);
  fs::remove_all(out);
}

TEST(ReportAggregate, UnfinishedRunsAreSkippedAndNamed) {
  const fs::path out = tempDir("skipped");
  runSeed(kRandom, out, 0);
  runSeed(kRandom, out, 1);
  runSeed(kRandom, out, 2);
  const fs::path failed = out / "seed-2" / "manifest.json";
  std::string m = readFile(failed);
  m.replace(m.find("\"success\""), 9, "\"failed: interrupted\"");
  skillspace::reports::writeFileAtomic(failed, m);
  const Result r = runSkillspace("report " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("skipped " + (out / "seed-2").string() + " (status: failed: interrupted)"), std::string::npos) << r.output;
  EXPECT_EQ(readCsv(out / "episodes.csv").rows.size(), 2u * 2u * 3u);  // seeds 0 and 1 x task sets x episodes
  EXPECT_NE(readFile(out / "summary.md").find("| multigoal | 2 | 6 |"), std::string::npos) << readFile(out / "summary.md");
  const auto manifest = nlohmann::json::parse(readFile(out / "manifest.json"));
  EXPECT_EQ(manifest.at("skipped").at(0).at("run"), "seed-2");
  fs::remove_all(out);
}

TEST(ReportAggregate, RunsOfDifferentConfigsAreRefusedNamingTheKey) {
  const fs::path out = tempDir("differ");
  runSeed(kRandom, out, 0);
  runSeed(kRandom, out, 1, " --set env.goal_radius=0.25");
  const Result r = runSkillspace("report " + out.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("`env.goal_radius`"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "episodes.csv")) << "nothing is written on a refusal";
  fs::remove_all(out);

  const fs::path none = tempDir("none");
  fs::create_directories(none / "seed-0");
  const Result n = runSkillspace("report " + none.string());
  EXPECT_EQ(n.code, 2) << n.output;
  EXPECT_NE(n.output.find("none of its seed-*/ runs finished"), std::string::npos) << n.output;
  fs::remove_all(none);
}

// A run made before a key existed has no line for it: it aggregates with a newer run that has the key at its
// default (the configs are compared as this binary resolves them), and not with one that has another value.
TEST(ReportAggregate, ARunWrittenBeforeAKeyExistedCountsItAtItsDefault) {
  const fs::path out = tempDir("older");
  runSeed(kRandom, out, 0);
  runSeed(kRandom, out, 1);
  const fs::path older = out / "seed-1" / "config.toml";
  std::string text = readFile(older);
  const std::string line = "arena_shape = \"square\"\n";
  ASSERT_NE(text.find(line), std::string::npos) << text;
  text.erase(text.find(line), line.size());
  skillspace::reports::writeFileAtomic(older, text);
  Result r = runSkillspace("report " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_TRUE(fs::exists(out / "episodes.csv"));
  fs::remove_all(out / "episodes.csv");
  const fs::path newer = out / "seed-0" / "config.toml";
  text = readFile(newer);
  text.replace(text.find(line), line.size(), "arena_shape = \"circle\"\n");
  skillspace::reports::writeFileAtomic(newer, text);
  r = runSkillspace("report " + out.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("`env.arena_shape` ('square' vs 'circle')"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out / "episodes.csv")) << "nothing is written on a refusal";
  fs::remove_all(out);
}

TEST(ReportAggregate, ASweepGetsOneTableRowPerCombinationAndClaim) {
  const fs::path out = tempDir("sweep");
  for (const std::string radius : {"0.25", "0.3"})
    for (int seed : {0, 1}) runSeed(kRandom, out / ("env.goal_radius=" + radius), seed, " --set env.goal_radius=" + radius);
  fs::create_directories(out / "env.goal_radius=0.35" / "seed-0");  // started, never finished
  const Result r = runSkillspace("report " + out.string());
  ASSERT_EQ(r.code, 0) << r.output;
  const std::string sweep = readFile(out / "sweep.md");
  EXPECT_NE(sweep.find("| combination | task set | seeds |"), std::string::npos) << sweep;
  for (const std::string row : {"| env.goal_radius=0.25 | multigoal | 2 |", "| env.goal_radius=0.25 | two-goal | 2 |",
                                "| env.goal_radius=0.3 | multigoal | 2 |", "| env.goal_radius=0.3 | two-goal | 2 |"})
    EXPECT_NE(sweep.find(row), std::string::npos) << row << "\n" << sweep;
  EXPECT_NE(sweep.find("`env.goal_radius=0.35`: no finished run"), std::string::npos) << sweep;
  EXPECT_EQ(readCsv(out / "env.goal_radius=0.3" / "episodes.csv").rows.size(), 2u * 2u * 3u);
  ASSERT_EQ(runSkillspace("report " + out.string()).code, 0);
  EXPECT_EQ(readFile(out / "sweep.md"), sweep);
  fs::remove_all(out);
}
