// pointmass-transfer's transfer units checkpoint mid-run (agent::TransferRun::checkpoint, every
// checkpoint_period low-level steps; experiments/README.md, "Checkpoints and --resume"): a run stopped inside
// a transfer unit, by the testing hook SKILLSPACE_STOP_AFTER_CHECKPOINTS (exit 3, as if killed) or by
// SIGKILL, and resumed continues that unit from its checkpoint (its next checkpoint is past the saved one)
// and writes the same CSV bytes as a straight run (deterministic mode). The binary is started without a
// shell (reports/process.h; posix_spawn for the killed one).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "agent/checkpoint.h"
#include "reports/atomic_file.h"
#include "reports/process.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using skillspace::reports::readFile;

// One pre-training (embedding: checkpoints at 100, 200, then done), then on `diagonal` the transfers
// embedding and flat (checkpoints at 100, 200, 300 low-level steps, between the evaluations at 0, 150,
// 300, 400; then done) and nlopt-search (done only): 12 unit checkpoints in all.
const std::vector<std::string> kRun = {
    "run", "pointmass-transfer", "--seeds", "0", "--quiet", "--set", "pretrain_steps=300", "--set",
    "checkpoint_period=100", "--set", "pretrain.trainer.warmup_steps=100", "--set", "transfer.env_steps=400", "--set",
    "transfer.eval_period=150", "--set", "transfer.eval_episodes=1", "--set", "transfer.learner.trainer.warmup_steps=50",
    "--set", "transfer.nlopt_search.budget_episodes=4", "--set", "transfer.nlopt_search.episodes_per_candidate=1",
    "--set", "transfer.nlopt_search.fresh_episodes=1", "--set", "tasks=[\"diagonal\"]", "--set",
    "methods=[\"embedding\", \"flat\", \"nlopt-search\"]"};
const char* kFiles[] = {"transfer.csv", "pretrain.csv", "z_trace.csv", "nlopt_search.csv", "summary.md"};
const std::string kEmbedding = "transfer-diagonal-embedding-seed0", kFlat = "transfer-diagonal-flat-seed0";

std::vector<std::string> command(std::vector<std::string> args) {
  args.insert(args.begin(), SKILLSPACE_BINARY);
  return args;
}
std::vector<std::string> run(const fs::path& out) {
  auto args = command(kRun);
  args.push_back("--out");
  args.push_back(out.string());
  return args;
}
std::vector<std::string> resume(const fs::path& dir) { return command({"run", "--resume", dir.string(), "--quiet"}); }

// Runs `argv`; stop_after > 0 sets SKILLSPACE_STOP_AFTER_CHECKPOINTS for it.
skillspace::reports::ProcessResult start(const std::vector<std::string>& argv, int stop_after = 0) {
  if (stop_after > 0) ::setenv("SKILLSPACE_STOP_AFTER_CHECKPOINTS", std::to_string(stop_after).c_str(), 1);
  auto r = skillspace::reports::runProcess(argv);
  ::unsetenv("SKILLSPACE_STOP_AFTER_CHECKPOINTS");
  return r;
}

fs::path freshDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("skillspace_transfer_resume_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

fs::path unitFile(const fs::path& dir, const std::string& unit) { return dir / "units" / (unit + ".ckpt"); }

// A unit's checkpoint: whether it is done, and the low-level steps it was saved at (-1: none saved).
struct UnitState {
  bool done = false;
  std::int64_t env_steps = -1;
};
UnitState unitState(const fs::path& dir, const std::string& unit) {
  const auto ck = skillspace::agent::Checkpoint::read(unitFile(dir, unit).string());
  return {ck.getInt("study/done") == 1, ck.has("study/env_steps") ? ck.getInt("study/env_steps") : -1};
}

void expectSameCsvs(const fs::path& straight, const fs::path& resumed) {
  for (const char* f : kFiles) EXPECT_EQ(readFile(straight / f), readFile(resumed / f)) << f;
  EXPECT_FALSE(fs::exists(resumed / "units")) << "units/ is removed after success";
}

}  // namespace

TEST(TransferResume, AStoppedTransferUnitContinuesFromItsCheckpointToTheStraightRunsCsvBytes) {
  const fs::path straight = freshDir("straight"), resumed = freshDir("resumed");
  auto r = start(run(straight));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Stop in the embedding transfer, right after its checkpoint at 200 low-level steps.
  r = start(run(resumed), 5);
  ASSERT_EQ(r.exit_code, 3) << r.output;
  EXPECT_FALSE(fs::exists(resumed / "transfer.csv"));
  UnitState s = unitState(resumed, kEmbedding);
  EXPECT_FALSE(s.done);
  EXPECT_EQ(s.env_steps, 200);
  // Resumed, its first checkpoint is the unit's next one (300), not a restart's first (100).
  r = start(resume(resumed), 1);
  ASSERT_EQ(r.exit_code, 3) << r.output;
  s = unitState(resumed, kEmbedding);
  EXPECT_FALSE(s.done);
  EXPECT_EQ(s.env_steps, 300) << "the resumed transfer unit started over";
  // Again, into the flat transfer: the embedding's done mark, then flat's checkpoints at 100 and 200.
  r = start(resume(resumed), 3);
  ASSERT_EQ(r.exit_code, 3) << r.output;
  EXPECT_TRUE(unitState(resumed, kEmbedding).done);
  s = unitState(resumed, kFlat);
  EXPECT_FALSE(s.done);
  EXPECT_EQ(s.env_steps, 200);
  r = start(resume(resumed), 1);
  ASSERT_EQ(r.exit_code, 3) << r.output;
  EXPECT_EQ(unitState(resumed, kFlat).env_steps, 300) << "the resumed flat transfer unit started over";
  // And finish.
  r = start(resume(resumed));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  expectSameCsvs(straight, resumed);
  fs::remove_all(straight);
  fs::remove_all(resumed);
}

TEST(TransferResume, ARunKilledWithSigkillInATransferUnitResumesToTheStraightRunsCsvBytes) {
  const fs::path straight = freshDir("kill_straight"), killed = freshDir("killed");
  auto r = start(run(straight));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  fs::create_directories(killed);
  const auto argv = run(killed);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int rc = ::posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ASSERT_EQ(rc, 0);
  // Killed as soon as the embedding transfer has written its first checkpoint (100 low-level steps).
  const fs::path unit = unitFile(killed, kEmbedding);
  for (int i = 0; i < 300000 && !fs::exists(unit); ++i) ::usleep(200);
  const bool written = fs::exists(unit);
  ::kill(pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(written) << "no transfer checkpoint within 60 s";
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);
  EXPECT_FALSE(fs::exists(killed / "transfer.csv")) << "killed before the end";
  const UnitState s = unitState(killed, kEmbedding);
  ASSERT_FALSE(s.done) << "the unit finished before it was killed";
  EXPECT_GT(s.env_steps, 0);
  r = start(resume(killed));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  expectSameCsvs(straight, killed);
  fs::remove_all(straight);
  fs::remove_all(killed);
}
