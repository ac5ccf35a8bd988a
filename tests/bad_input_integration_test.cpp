// Bad input through the `skillspace` executable (issue 12): every one is refused with exit code 2 and a
// message naming what is wrong, before anything is written, and a refused `run --resume` leaves every file
// of the run byte for byte as it was. Each command runs under `timeout` in a fresh working directory, so that
// a hang shows as exit 124 and a file written outside --out shows in the working directory.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "reports/atomic_file.h"
#include "tests/cli_test_util.h"

namespace fs = std::filesystem;
using skillspace::reports::readFile;

namespace {

using Result = skillspace::testing::CliResult;  // code 124: timed out; -1: ended by a signal

// Runs the binary with `args` in the working directory `cwd`, under a time limit.
Result run(const std::string& args, const fs::path& cwd, const std::string& env = "", int timeout_s = 60) {
  return skillspace::testing::runCommandLine("cd '" + cwd.string() + "' && " + env + (env.empty() ? "" : " ") +
                                             "timeout -s KILL " + std::to_string(timeout_s) + " " + SKILLSPACE_BINARY +
                                             " " + args + " 2>&1");
}

fs::path tempDir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("skillspace_bad_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Every entry under `dir`: its type and, for a regular file, a digest of its bytes; a symlink its target.
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> s;
  if (!fs::exists(fs::symlink_status(dir))) return s;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator(); ++it) {
    const auto st = it->symlink_status();
    const std::string rel = it->path().lexically_relative(dir).string();
    if (fs::is_symlink(st)) s[rel] = "symlink:" + fs::read_symlink(it->path()).string();
    else if (fs::is_directory(st)) s[rel] = "dir";
    else if (fs::is_regular_file(st)) {
      const std::string bytes = readFile(it->path());
      s[rel] = "file:" + std::to_string(bytes.size()) + ":" + std::to_string(std::hash<std::string>{}(bytes));
    } else {
      s[rel] = "special";
    }
  }
  return s;
}

// The entries added, removed or changed from `a` to `b`, for a failure message ("" when none).
std::string changes(const std::map<std::string, std::string>& a, const std::map<std::string, std::string>& b) {
  std::string d;
  for (const auto& [k, v] : a)
    if (!b.count(k)) d += " removed " + k + ";";
    else if (b.at(k) != v) d += " changed " + k + ";";
  for (const auto& [k, v] : b)
    if (!a.count(k)) d += " added " + k + ";";
  return d;
}

std::string replaceAll(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t i = 0; (i = s.find(from, i)) != std::string::npos; i += to.size()) s.replace(i, from.size(), to);
  return s;
}

void writeText(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

// Expects exit 2 with `needle` in the message, no file under `out` and the working directory as it was.
void expectRefused(const std::string& args, const std::string& needle, const fs::path& cwd, const fs::path& out = {}) {
  const auto before = snapshot(cwd);
  const Result r = run(args, cwd);
  EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
  EXPECT_NE(r.output.find(needle), std::string::npos) << args << "\n" << r.output;
  EXPECT_NE(r.output.find("skillspace: error: "), std::string::npos) << args << "\n" << r.output;
  if (!out.empty()) {
    EXPECT_FALSE(fs::exists(fs::symlink_status(out))) << args << ": " << out << " was written";
  }
  EXPECT_EQ(changes(before, snapshot(cwd)), "") << args << ": files changed in the working directory";
}

// expectRefused in a fresh working directory, for a command writing to --out o.
void expectRefusedInTempDir(const std::string& args, const std::string& needle) {
  const fs::path root = tempDir("fresh");
  expectRefused(args, needle, root, root / "o");
  fs::remove_all(root);
}

// The tiny multigoal budget of tests/cli_integration_test.cpp (checkpoints at 100 and 200 steps, then done).
const std::string kBudget =
    " --set env_steps=300 --set eval_period=100 --set eval_episodes=1 --set eval_rollouts=2"
    " --set learner.trainer.warmup_steps=50 --set learner.trainer.metrics_period=20";
// One seed, two variants: units bernoulli-seed0 and gaussian-seed0.
const std::string kMultigoal = "run multigoal --seeds 0" + kBudget;

// A multigoal run stopped (as if killed) after its 4th unit checkpoint: bernoulli-seed0 done, gaussian-seed0
// with one checkpoint. Made once; each test works on a copy.
const fs::path& stoppedRun() {
  static const fs::path dir = [] {
    const fs::path root = tempDir("stopped");
    const Result r = run(kMultigoal + " --quiet --out run", root, "SKILLSPACE_STOP_AFTER_CHECKPOINTS=4");
    EXPECT_EQ(r.code, 3) << r.output;
    return root / "run";
  }();
  static const struct Cleanup {
    ~Cleanup() { fs::remove_all(dir.parent_path()); }
  } cleanup;
  return dir;
}

fs::path copyOfStoppedRun(const std::string& name) {
  const fs::path root = tempDir(name);
  fs::copy(stoppedRun(), root / "run", fs::copy_options::recursive);
  return root;
}

// A refused --resume of `root`/run: exit 2 naming `needle`, and every file as it was.
void expectResumeRefused(const fs::path& root, const std::string& needle, const std::string& extra = "") {
  const auto before = snapshot(root);
  const Result r = run("run --resume run --quiet" + extra, root);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(needle), std::string::npos) << r.output;
  EXPECT_EQ(changes(before, snapshot(root)), "") << "a refused --resume changed files";
}

// A finished pointmass-random run (seconds) in `root`/run, for the report tests.
fs::path finishedRandomRun(const std::string& name) {
  const fs::path root = tempDir(name);
  const Result r = run("run pointmass-random --quiet --set episodes=3 --out run", root);
  EXPECT_EQ(r.code, 0) << r.output;
  return root;
}

// Holds the lock of a run directory as a skillspace process does (flock on .skillspace.lock with its pid).
struct HeldLock {
  int fd;
  explicit HeldLock(const fs::path& dir) {
    fd = ::open((dir / ".skillspace.lock").c_str(), O_RDWR | O_CREAT, 0644);
    EXPECT_GE(fd, 0);
    EXPECT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
    const std::string pid = std::to_string(::getpid()) + "\n";
    EXPECT_EQ(::write(fd, pid.data(), pid.size()), static_cast<ssize_t>(pid.size()));
  }
  ~HeldLock() { ::close(fd); }
};

}  // namespace

// --- item 3: bad input found only after work had started ----------------------------------------------------

TEST(BadInput, LearningRateZeroIsOutsideTheRange) {
  expectRefusedInTempDir("run multigoal --quiet --set learner.policy.learning_rate=0 --out o", "learner.policy.learning_rate");
  const fs::path root = tempDir("lr");
  const Result r = run("run multigoal --quiet --set learner.critic.learning_rate=0 --out o", root);
  EXPECT_EQ(r.output.find("[0, 1]"), std::string::npos) << r.output;  // the range printed excludes 0
  fs::remove_all(root);
}

TEST(BadInput, ReplaySmallerThanAnEpisode) {
  expectRefusedInTempDir("run multigoal --quiet --set learner.replay.capacity=10 --out o", "learner.replay.capacity");
  expectRefusedInTempDir("run pointmass-transfer --quiet --set pretrain.replay.capacity=10 --out o", "pretrain.replay.capacity");
}

TEST(BadInput, BatchProductOverflowingAnInt) {
  expectRefusedInTempDir("run multigoal --quiet --set learner.batch_size=4096 --set learner.retrace.sequence_length=1000"
                         " --set learner.retrace.action_samples=1000 --out o",
                         "more than 2147483647");
}

TEST(BadInput, TransferSequenceWithOneGoalTwice) {
  expectRefusedInTempDir("run pointmass-transfer --quiet --set 'tasks=[\"sequence\"]' --set env.sequence_first=1"
                         " --set env.sequence_second=1 --out o",
                         "sequence_second must differ");
}

// --- item 4: unbounded resources ---------------------------------------------------------------------------

TEST(BadInput, HugeNetworkRefusedByTheMemoryLimit) {
  std::string hidden = "[";
  for (int i = 0; i < 64; ++i) hidden += (i ? "," : "") + std::string("4096");
  hidden += "]";
  expectRefusedInTempDir("run multigoal --quiet --set 'learner.policy.hidden=" + hidden + "' --out o", "--max-memory");
  // The limit is the user's: a default run fits the default, not 1M; a bad size is refused.
  expectRefusedInTempDir("run multigoal --quiet --max-memory 1M --out o", "more than the limit of 1.0 MiB");
  expectRefusedInTempDir("run multigoal --quiet --max-memory lots --out o", "--max-memory \"lots\"");
}

TEST(BadInput, ConfigThatIsADeviceOrAFifo) {
  const fs::path root = tempDir("special");
  fs::create_symlink("/dev/zero", root / "zero.toml");
  ASSERT_EQ(::mkfifo((root / "fifo.toml").c_str(), 0644), 0);
  expectRefused("run zero.toml --quiet --out o", "not a regular file", root, root / "o");
  expectRefused("run fifo.toml --quiet --out o", "not a regular file", root, root / "o");
  fs::remove_all(root);
}

TEST(BadInput, CsvThatIsADevice) {
  const fs::path root = finishedRandomRun("csvzero");
  fs::remove(root / "run" / "episodes.csv");
  fs::create_symlink("/dev/zero", root / "run" / "episodes.csv");
  const auto before = snapshot(root);
  const Result r = run("report run", root);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("episodes.csv: not a regular file"), std::string::npos) << r.output;
  EXPECT_EQ(changes(before, snapshot(root)), "");
  fs::remove_all(root);
}

// --- item 5: garbled CSV files for `skillspace report` -----------------------------------------------------

TEST(BadInput, ReportOfAGarbledCsvNamesFileLineAndColumn) {
  const fs::path root = finishedRandomRun("garbled");
  const fs::path csv = root / "run" / "episodes.csv";
  const std::string good = readFile(csv);
  {
    writeText(csv, good + "pointmass-random,multigoal,0\n");  // a short row
    const Result r = run("report run", root);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("episodes.csv:"), std::string::npos) << r.output;
    EXPECT_NE(r.output.find("3 fields, but the header has 7"), std::string::npos) << r.output;
  }
  {
    std::string bad = good;
    const auto line2 = bad.find('\n') + 1;
    const auto comma = bad.rfind(',', bad.find('\n', line2));  // the last field of row 1 (length)
    bad.replace(comma + 1, bad.find('\n', line2) - comma - 1, "abc");
    writeText(csv, bad);
    const Result r = run("report run", root);
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find("episodes.csv:2: column 7 (\"length\"): \"abc\" is not a number"), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find("stod"), std::string::npos) << r.output;
  }
  fs::remove_all(root);
}

TEST(BadInput, ReportOfAGarbledDidacticCsvThatOnlyAFigureReads) {
  const fs::path root = tempDir("garbled_didactic");
  ASSERT_EQ(run(kMultigoal + " --quiet --set 'variants=[\"gaussian\"]' --out run", root).code, 0);
  const fs::path csv = root / "run" / "trajectories.csv";
  writeText(csv, readFile(csv) + "multigoal,gaussian,0,0,0,x,y,1,2,3\n");  // z0, z1 not numbers
  const Result r = run("report run", root);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("trajectories.csv:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("is not a number"), std::string::npos) << r.output;
  fs::remove_all(root);
}

// --- item 6: a refused --resume writes nothing -------------------------------------------------------------

TEST(BadInput, ResumeWithAnEditedConfigChangesNothing) {
  const fs::path root = copyOfStoppedRun("edited");
  const fs::path config = root / "run" / "config.toml";
  writeText(config, replaceAll(readFile(config), "eval_episodes = 1", "eval_episodes = 2"));
  expectResumeRefused(root, "was written under another config");
  fs::remove_all(root);
}

TEST(BadInput, ResumeWithAnotherUnitsCheckpointChangesNothing) {
  const fs::path root = copyOfStoppedRun("foreign");
  const fs::path units = root / "run" / "units";
  fs::copy_file(units / "bernoulli-seed0.ckpt", units / "gaussian-seed0.ckpt", fs::copy_options::overwrite_existing);
  expectResumeRefused(root, "holds the checkpoint of unit bernoulli-seed0, not of gaussian-seed0");
  fs::remove_all(root);
}

TEST(BadInput, ResumeWithAManifestOutOfRangeChangesNothing) {
  const fs::path root = copyOfStoppedRun("manifest");
  const fs::path manifest = root / "run" / "manifest.json";
  const std::string good = readFile(manifest);
  writeText(manifest, replaceAll(good, "\"threads\": 1", "\"threads\": 300"));
  expectResumeRefused(root, "\"threads\" must be an integer in [1, 256], got 300");
  writeText(manifest, replaceAll(good, "\"jobs\": 1", "\"jobs\": \"x\""));
  expectResumeRefused(root, "\"jobs\" must be an integer in [1, 1024], got \"x\"");
  writeText(manifest, "[1, 2]");
  expectResumeRefused(root, "expected a JSON object");
  fs::remove_all(root);
}

TEST(BadInput, ResumeWithUnitsReplacedByAFileChangesNothing) {
  const fs::path root = copyOfStoppedRun("unitsfile");
  fs::remove_all(root / "run" / "units");
  writeText(root / "run" / "units", "not a directory\n");
  expectResumeRefused(root, "units is not a directory");
  fs::remove(root / "run" / "units");
  fs::create_directories(root / "run" / "units");
  ASSERT_EQ(::mkfifo((root / "run" / "units" / "gaussian-seed0.ckpt").c_str(), 0644), 0);
  expectResumeRefused(root, "not a regular file");
  fs::remove_all(root);
}

TEST(BadInput, ResumeStillWorksAfterTheRefusals) {
  const fs::path root = copyOfStoppedRun("works");
  const Result r = run("run --resume run --quiet", root);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(readFile(root / "run" / "manifest.json").find("\"status\": \"success\""), std::string::npos);
  EXPECT_FALSE(fs::exists(root / "run" / ".skillspace.lock"));  // released and removed
  fs::remove_all(root);
}

// --- item 7: one process per run directory -----------------------------------------------------------------

TEST(BadInput, ALockedRunDirectoryIsRefusedNamingTheOwner) {
  const fs::path root = copyOfStoppedRun("locked");
  {
    HeldLock lock(root / "run");
    const std::string pid = "pid " + std::to_string(::getpid());
    expectResumeRefused(root, pid);
    const auto before = snapshot(root);
    for (const std::string& args : std::vector<std::string>{"report run", kMultigoal + " --quiet --force --out run"}) {
      const Result r = run(args, root);
      EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
      EXPECT_NE(r.output.find(pid), std::string::npos) << args << "\n" << r.output;
    }
    EXPECT_EQ(changes(before, snapshot(root)), "");
  }
  fs::remove_all(root);
}

TEST(BadInput, ResumeWhileTheRunIsGoingIsRefused) {
  const fs::path root = tempDir("concurrent");
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::chdir(root.c_str());
    ::execl(SKILLSPACE_BINARY, SKILLSPACE_BINARY, "run", "multigoal", "--quiet", "--seeds", "0", "--set", "env_steps=1000000",
            "--out", "run", static_cast<char*>(nullptr));
    ::_exit(127);
  }
  // Wait until the run holds its lock and has written its manifest.
  for (int i = 0; i < 600 && !(fs::exists(root / "run" / ".skillspace.lock") && fs::exists(root / "run" / "manifest.json")); ++i)
    ::usleep(50000);
  const Result r = run("run --resume run --quiet", root);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("pid " + std::to_string(child)), std::string::npos) << r.output;
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  fs::remove_all(root);
}

// --- item 8: empty and over-long arguments -----------------------------------------------------------------

TEST(BadInput, EmptyOutAndSeeds) {
  const fs::path root = tempDir("empty");
  expectRefused("run multigoal --quiet --out ''", "--out \"\"", root);
  EXPECT_FALSE(fs::exists(root / "out"));
  expectRefused("run multigoal --quiet --seeds '' --out o", "--seeds \"\"", root, root / "o");
  expectRefused("run --resume ''", "--resume \"\"", root);
  fs::remove_all(root);
}

TEST(BadInput, OverLongPaths) {
  const fs::path root = tempDir("long");
  expectRefused("run multigoal --quiet --out " + std::string(300, 'a'), "more than 255", root);
  std::string deep;
  for (int i = 0; i < 30; ++i) deep += (i ? "/" : "") + std::string(200, 'b');
  expectRefused("run multigoal --quiet --out " + deep, "more than 4096", root);
  expectRefused("report " + std::string(300, 'c'), "more than 255", root);
  fs::remove_all(root);
}

// --- item 11: help and messages ----------------------------------------------------------------------------

TEST(BadInput, RunHelpNamesTomlAndTheExitCodes) {
  const fs::path root = tempDir("help");
  const Result r = run("run --help", root);
  EXPECT_EQ(r.code, 0);
  EXPECT_NE(r.output.find("must end in .toml"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("Exit codes"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("2 bad input"), std::string::npos) << r.output;
  fs::remove_all(root);
}

TEST(BadInput, MessagesThatMisled) {
  const fs::path root = tempDir("messages");
  fs::create_directories(root / "dir.toml");
  expectRefused("run dir.toml --out o", "is a directory", root, root / "o");
  writeText(root / "five.toml", "study = 5\n");
  expectRefused("run five.toml --out o", "study must be a string naming the study (see `skillspace list`), got 5", root,
                root / "o");
  fs::create_directories(root / "plain");
  expectRefused("run plain --out o", "plain is a directory", root, root / "o");
  const Result r = run("run multigoal --quiet --set learner.embedding.log_std_min=3 --set learner.embedding.init_log_std=3.5"
                       " --set learner.embedding.log_std_max=2 --out o",
                       root);
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("learner.embedding.log_std_min must be below"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("embedding.embedding"), std::string::npos) << r.output;
  fs::remove_all(root);
}

TEST(BadInput, StartLineNamesStudyUnitsAndDirectory) {
  const fs::path root = tempDir("start");
  const Result r = run(kMultigoal + " --set 'variants=[\"gaussian\"]' --out run", root);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("multigoal: 1 unit (gaussian-seed0), up to 1 at once, into run"), std::string::npos) << r.output;
  fs::remove_all(root);
}

// --- the corpus: at least 100 bad inputs, each exit 2, no hang, nothing written ----------------------------

TEST(BadInput, CorpusOfBadInputsIsRefusedWithoutWriting) {
  const fs::path root = tempDir("corpus");
  // Files the cases name (made before the snapshot; a case must leave them as they are).
  writeText(root / "syntax.toml", "study = \"multigoal\"\nenv_steps = [\n");
  writeText(root / "nostudy.toml", "env_steps = 100\n");
  writeText(root / "unknown.toml", "study = \"nope\"\n");
  writeText(root / "empty.toml", "");
  writeText(root / "binary.toml", std::string("\0\1\2\3\xff\xfe", 6));
  writeText(root / "notoml.txt", "study = \"multigoal\"\n");
  writeText(root / "badkey.toml", "study = \"multigoal\"\n[learner]\nbatch = 3\n");
  writeText(root / "badsection.toml", "study = \"multigoal\"\nlearner = 3\n");
  writeText(root / "badpreset.toml", "study = \"multigoal\"\n[learner]\npreset = \"nope\"\n");
  fs::create_directories(root / "dir.toml");
  fs::create_symlink("/dev/zero", root / "zero.toml");
  fs::create_symlink("nowhere.toml", root / "dangling.toml");
  ASSERT_EQ(::mkfifo((root / "fifo.toml").c_str(), 0644), 0);
  writeText(root / "afile", "x");
  fs::create_directories(root / "norun");

  std::vector<std::string> cases;
  // Config values: wrong type, out of range, non-finite, for keys of every kind.
  const char* keys[] = {"env_steps", "eval_period", "eval_episodes", "eval_rollouts", "learner.batch_size",
                        "learner.retrace.sequence_length", "learner.retrace.action_samples", "learner.replay.capacity",
                        "learner.policy.learning_rate", "learner.critic.learning_rate", "learner.embedding.z_size",
                        "learner.inference.history", "env.horizon", "env.mass", "learner.alpha1",
                        "learner.trainer.replay_ratio"};
  const char* values[] = {"'\"abc\"'", "'[1, 2]'", "true", "-5", "1e12", "nan"};
  for (const char* k : keys)
    for (const char* v : values) cases.push_back("run multigoal --quiet --out o --set " + std::string(k) + "=" + v);
  for (const std::string s : {"pointmass-random", "pointmass-transfer", "duplicate-tasks", "two-goal", "didactic"})
    cases.push_back("run " + s + " --quiet --out o --set no_such_key=1");
  for (const std::string extra :
       {"--set learner.policy.hidden=[-1]", "--set learner.policy.hidden=[0]", "--set 'variants=[]'", "--set 'variants=[\"x\"]'",
        "--set seeds=[]", "--set seeds=[-1]", "--set learner.variant=nope", "--set learner.embedding.family=3",
        "--set learner=3", "--set env.task_set=nope", "--set env.directions_deg=[]", "--set learner.replay.capacity=49",
        "--set learner.embedding.log_std_min=3", "--set study=two-goal", "--set =3", "--set novalue",
        "--set a..b=1", "--set env.mass.x=1", "--seeds 5-1", "--seeds x", "--seeds 1,,2", "--seeds 99999999",
        "--threads 0", "--threads 300", "--jobs -1", "--jobs x", "--jobs 5000", "--max-memory 0", "--max-memory 1K",
        "--max-memory -1G", "--max-memory 2X", "--max-memory 1M", "--no-such-flag"})
    cases.push_back("run multigoal --quiet --out o " + extra);
  for (const std::string file : {"syntax.toml", "nostudy.toml", "unknown.toml", "empty.toml", "binary.toml", "notoml.txt",
                                 "badkey.toml", "badsection.toml", "badpreset.toml", "dir.toml", "zero.toml",
                                 "dangling.toml", "fifo.toml", "missing.toml", "/nonexistent/x.toml"})
    cases.push_back("run " + file + " --quiet --out o");
  for (const std::string& args : std::vector<std::string>{"run", "run --quiet", "run no-such-study --out o", "run multigoal --out ''", "run multigoal --seeds ''",
        "run multigoal --out afile", "run --resume ''", "run --resume norun", "run --resume afile",
        "run --resume nowhere", "run --resume norun --out o", "report", "report ''", "report norun",
        "report afile", "report nowhere", "frobnicate", "render", "render nope --out o.png", "bench nope",
        "run multigoal --out " + std::string(256, 'x'), "report " + std::string(5000, 'y')})
    cases.push_back(args);
  ASSERT_GE(cases.size(), 100u);

  const auto before = snapshot(root);
  for (const auto& args : cases) {
    const Result r = run(args, root, "", 30);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;  // not 0, 1, a signal (-1) or a time-out (124)
    const std::string changed = changes(before, snapshot(root));
    EXPECT_EQ(changed, "") << args << ": wrote or changed files";
    if (!changed.empty()) {  // keep the next cases independent
      fs::remove_all(root / "o");
      fs::remove_all(root / "out");
    }
  }
  fs::remove_all(root);
}
