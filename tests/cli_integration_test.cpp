// The `skillspace` executable end to end: exit codes, messages, run directory contents.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sys/wait.h>

#include "reports/atomic_file.h"
#include "reports/csv.h"

namespace fs = std::filesystem;

namespace {

struct Result {
  int code;
  std::string output;  // stdout and stderr
};

Result runSkillspace(const std::string& args) {
  const std::string cmd = std::string(SKILLSPACE_BINARY) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  while (std::size_t n = fread(buf.data(), 1, buf.size(), p)) out.append(buf.data(), n);
  const int status = pclose(p);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

fs::path tempDir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("skillspace_cli_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

const char* kTiny = " --set episodes=3 --set 'task_sets=[\"multigoal\", \"sequence\"]' --quiet";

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
                        Case{"frobnicate", ""},
                        Case{"report /nonexistent", "not a run directory"},
                        Case{"bench no-such-bench", "unknown benchmark"}}) {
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
      {"inference_error.csv", {"study", "variant", "seed", "task", "rollout", "step", "abs_error"}},
      {"coverage.csv", {"study", "variant", "seed", "goal", "fraction"}},
      {"trajectories.csv", {"study", "variant", "seed", "task", "rollout", "z0", "z1", "z2", "t", "x", "y"}}};
  for (const std::string study : {"multigoal", "duplicate-tasks", "two-goal"}) {
    const fs::path d = tempDir("study_" + study);
    const Result r = runSkillspace("run " + study + " --out " + d.string() + tiny);
    ASSERT_EQ(r.code, 0) << study << "\n" << r.output;
    for (const auto& [file, header] : files) {
      const auto t = skillspace::reports::readCsv(d / file);
      EXPECT_EQ(t.header, header) << study << " " << file;
      if (file != "kl.csv" || study != "multigoal") EXPECT_FALSE(t.rows.empty()) << study << " " << file;
    }
    const std::string before = skillspace::reports::readFile(d / "summary.md");
    fs::remove(d / "summary.md");
    ASSERT_EQ(runSkillspace("report " + d.string()).code, 0);
    EXPECT_EQ(skillspace::reports::readFile(d / "summary.md"), before) << study;
    fs::remove_all(d);
  }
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
