// The checks that refuse bad input before a run starts (issue 12), one by one: readFile on what is not a
// regular file, CSV numbers, the run directory lock, the learner's rules across sections and its memory
// estimate, --max-memory sizes, and the key paths of validate() messages.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "agent/learner_budget.h"
#include "experiments/config_io.h"
#include "experiments/resources.h"
#include "reports/atomic_file.h"
#include "reports/csv.h"
#include "reports/run_directory.h"

namespace fs = std::filesystem;
using namespace skillspace;

namespace {
fs::path tempDir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("skillspace_checks_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string messageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(InputChecks, ReadFileTakesRegularFilesOnlyAndCapsTheSize) {
  const fs::path d = tempDir("read");
  std::ofstream(d / "a.txt") << "12345";
  EXPECT_EQ(reports::readFile(d / "a.txt"), "12345");
  EXPECT_THROW(reports::readFile(d / "a.txt", 4), reports::UnreadableFileError);
  EXPECT_THROW(reports::readFile(d), reports::UnreadableFileError);
  EXPECT_THROW(reports::readFile(d / "missing"), reports::UnreadableFileError);
  EXPECT_THROW(reports::readFile("/dev/zero"), reports::UnreadableFileError);
  ASSERT_EQ(::mkfifo((d / "fifo").c_str(), 0644), 0);
  EXPECT_NE(messageOf([&] { reports::readFile(d / "fifo"); }).find("a FIFO"), std::string::npos);  // and does not block
  fs::remove_all(d);
}

TEST(InputChecks, CsvNumbersAreParsedStrictlyNamingLineAndColumn) {
  const fs::path d = tempDir("csv");
  std::ofstream(d / "a.csv") << "name,x\n\"a\nb\",1.5\nc,nan\nd,1e3x\n";
  const auto t = reports::readCsv(d / "a.csv");
  ASSERT_EQ(t.lines, (std::vector<std::size_t>{2, 4, 5}));  // a quoted newline makes row 1 two lines long
  EXPECT_EQ(t.number(0, 1), 1.5);
  EXPECT_TRUE(std::isnan(t.number(1, 1)));
  EXPECT_NE(messageOf([&] { t.number(2, 1); }).find("a.csv:5: column 2 (\"x\"): \"1e3x\" is not a number"), std::string::npos);
  EXPECT_NE(messageOf([&] { reports::readCsvChecked(d / "a.csv", {"name", "y"}, {"name"}); }).find("expected \"name,y\""),
            std::string::npos);
  EXPECT_THROW(reports::readCsvChecked(d / "a.csv", {"name", "x"}, {"name"}), reports::CsvError);
  fs::remove_all(d);
}

TEST(InputChecks, RunLockRefusesASecondHolderAndCleansUp) {
  const fs::path d = tempDir("lock");
  {
    reports::RunLock first(d);
    const std::string pid = std::to_string(::getpid());
    EXPECT_EQ(reports::readFile(d / reports::RunLock::kFileName), pid + "\n");
    const std::string msg = messageOf([&] { reports::RunLock second(d); });  // another open file description
    EXPECT_NE(msg.find("in use by another skillspace process (pid " + pid + ")"), std::string::npos) << msg;
  }
  EXPECT_FALSE(fs::exists(d / reports::RunLock::kFileName));  // created here, so removed
  {
    std::ofstream(d / reports::RunLock::kFileName) << "999999\n";  // a stale file of a killed process
    { reports::RunLock taken(d); }                                   // taken over, not marked: left as it was
    EXPECT_EQ(reports::readFile(d / reports::RunLock::kFileName), "999999\n");
    {
      reports::RunLock taken(d);
      taken.markOwner();
      EXPECT_EQ(reports::readFile(d / reports::RunLock::kFileName), std::to_string(::getpid()) + "\n");
    }
    EXPECT_FALSE(fs::exists(d / reports::RunLock::kFileName));
  }
  fs::remove_all(d);
}

TEST(InputChecks, LearnerFitsItsEnvironment) {
  agent::LearnerConfig c;
  const agent::LearnerShape shape{4, 2, 4, 50};
  EXPECT_NO_THROW(agent::checkLearnerFits(c, shape, "learner", "env.horizon"));
  c.replay.capacity = 49;
  EXPECT_NE(messageOf([&] { agent::checkLearnerFits(c, shape, "learner", "env.horizon"); })
                .find("learner.replay.capacity = 49 is smaller than one episode (env.horizon gives 50 steps)"),
            std::string::npos);
  c = {};
  c.batch_size = 4096, c.retrace.sequence_length = 1000, c.retrace.action_samples = 1000;
  EXPECT_NE(messageOf([&] { agent::checkLearnerFits(c, shape, "", "env.horizon"); }).find("= 4100096000 network columns"),
            std::string::npos);
  c = {};
  c.policy.hidden = std::vector<int>(130, 4096);  // 130 × 4096² > 2^31 parameters: Mlp counts them in an int
  EXPECT_NE(messageOf([&] { agent::checkLearnerFits(c, shape, "learner", "env.horizon"); }).find("learner.policy.hidden gives"),
            std::string::npos);
  c.policy.hidden = std::vector<int>(64, 4096);  // fits an int, not the memory (below)
  EXPECT_NO_THROW(agent::checkLearnerFits(c, shape, "learner", "env.horizon"));
  // The estimate grows with what the config holds: the replay, the networks.
  agent::LearnerConfig small, big_replay, big_net;
  big_replay.replay.capacity = 10 * small.replay.capacity;
  big_net.critic.hidden = {1000, 1000};
  EXPECT_GT(agent::estimateLearnerBytes(big_replay, shape), agent::estimateLearnerBytes(small, shape));
  EXPECT_GT(agent::estimateLearnerBytes(big_net, shape), agent::estimateLearnerBytes(small, shape));
  EXPECT_GT(agent::estimateLearnerBytes(c, shape), std::int64_t(16) << 30);  // 64 × 4096² floats and more
}

TEST(InputChecks, ByteSizes) {
  using experiments::parseByteSize;
  EXPECT_EQ(parseByteSize("512M", "--max-memory"), std::int64_t(512) << 20);
  EXPECT_EQ(parseByteSize("8G", "--max-memory"), std::int64_t(8) << 30);
  EXPECT_EQ(parseByteSize("1.5GiB", "--max-memory"), std::int64_t(3) << 29);
  EXPECT_EQ(parseByteSize("2097152", "--max-memory"), std::int64_t(2) << 20);
  for (const char* bad : {"", "x", "-1G", "1K", "2X", "G", "1e400", "nan"})
    EXPECT_THROW(parseByteSize(bad, "--max-memory"), experiments::ConfigError) << bad;
  EXPECT_EQ(experiments::formatBytes(std::int64_t(3) << 29), "1.5 GiB");
}

TEST(InputChecks, ValidateMessagesNameTheKeyOnce) {
  using experiments::joinKeyPath;
  EXPECT_EQ(joinKeyPath("learner.embedding", "embedding.log_std_min must be below"), "learner.embedding.log_std_min must be below");
  EXPECT_EQ(joinKeyPath("learner", "embedding.log_std_min must be below"), "learner.embedding.log_std_min must be below");
  EXPECT_EQ(joinKeyPath("learner", "learner.x must"), "learner.x must");
  EXPECT_EQ(joinKeyPath("", "seeds must"), "seeds must");
  EXPECT_EQ(joinKeyPath("transfer.learner", "policy.hidden entries"), "transfer.learner.policy.hidden entries");
}
