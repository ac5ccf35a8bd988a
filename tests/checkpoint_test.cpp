// Checkpoints: round trips of every section type, refusal of truncated / corrupt / foreign files
// with the previous checkpoint left untouched, crash between write and rename, non-finite values refused.
#include "agent/checkpoint.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "gnuplot_test_util.h"  // test::listDir

namespace skillspace::agent {
namespace {

namespace fs = std::filesystem;

std::string readBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void writeBytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// A fresh directory per test, removed afterwards.
class CheckpointFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("skillspace_ckpt_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

Checkpoint sampleCheckpoint() {
  Checkpoint ck;
  Eigen::VectorXf vf(4);
  vf << 1.0f, -0.0f, std::numeric_limits<float>::denorm_min(), 3.4e38f;
  Eigen::VectorXd vd(3);
  vd << M_PI, -1e-300, std::nextafter(1.0, 2.0);
  Eigen::MatrixXf mf = Eigen::MatrixXf::Random(3, 5);
  Eigen::MatrixXd md = Eigen::MatrixXd::Random(2, 7);
  ck.putVector("vf", vf);
  ck.putVector("vd", vd);
  ck.putMatrix("mf", mf);
  ck.putMatrix("md", md);
  ck.putInt("updates", -1234567890123LL);
  const char variant[] = "embedding\n\0with nul";
  ck.putString("variant", std::string(variant, sizeof variant - 1));
  ck.putBytes("replay", std::string("\x00\x01\xff raw", 7));
  std::mt19937_64 rng(42);
  for (int i = 0; i < 1000; ++i) rng();
  ck.putRng("rng", rng);
  return ck;
}

TEST(Crc32, MatchesTheStandardCheckValue) {
  // The CRC-32/ISO-HDLC check value (as zlib's crc32) of "123456789".
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(crc32("6789", 4, crc32("12345", 5)), 0xCBF43926u);
}

TEST_F(CheckpointFiles, RoundTripOfEveryTypeIsBitIdentical) {
  const Checkpoint ck = sampleCheckpoint();
  const fs::path path = dir_ / "ck.bin";
  ck.write(path.string());
  const Checkpoint in = Checkpoint::read(path.string());
  EXPECT_EQ(in.sectionNames(), ck.sectionNames());
  EXPECT_EQ(in.source(), path.string());

  const Eigen::VectorXf vf = ck.getVector<float>("vf"), vf2 = in.getVector<float>("vf");
  ASSERT_EQ(vf2.size(), 4);
  EXPECT_EQ(std::memcmp(vf.data(), vf2.data(), sizeof(float) * 4), 0);
  EXPECT_TRUE(std::signbit(vf2(1)));
  const Eigen::VectorXd vd = ck.getVector<double>("vd"), vd2 = in.getVector<double>("vd");
  EXPECT_EQ(std::memcmp(vd.data(), vd2.data(), sizeof(double) * 3), 0);
  const Eigen::MatrixXf mf = in.getMatrix<float>("mf");
  ASSERT_EQ(mf.rows(), 3);
  ASSERT_EQ(mf.cols(), 5);
  EXPECT_EQ(mf, ck.getMatrix<float>("mf"));
  EXPECT_EQ(in.getMatrix<double>("md"), ck.getMatrix<double>("md"));
  EXPECT_EQ(in.getInt("updates"), -1234567890123LL);
  EXPECT_EQ(in.getString("variant"), ck.getString("variant"));
  EXPECT_EQ(in.getBytes("replay"), std::string("\x00\x01\xff raw", 7));
  // save; load; save is byte-identical.
  EXPECT_EQ(in.serialize(), ck.serialize());
  EXPECT_EQ(readBytes(path), ck.serialize());
}

TEST(Checkpoint, RestoredRngContinuesTheSameStream) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < 313; ++i) rng();  // mid-way through the state array
  Checkpoint ck;
  ck.putRng("rng", rng);
  const Checkpoint in = Checkpoint::parse(ck.serialize());
  std::mt19937_64 restored(999);
  in.getRng("rng", restored);
  for (int i = 0; i < 2000; ++i) ASSERT_EQ(restored(), rng()) << "draw " << i;
}

TEST(Checkpoint, StridedAndExpressionInputsAreStoredDense) {
  Eigen::MatrixXd m = Eigen::MatrixXd::Random(6, 4);
  Checkpoint ck;
  ck.putMatrix("block", m.block(1, 1, 3, 2));
  ck.putVector("row", m.row(2).transpose());
  ck.putVector("scaled", (2.0 * m.col(0)).eval());
  EXPECT_EQ(ck.getMatrix<double>("block"), m.block(1, 1, 3, 2));
  EXPECT_EQ(ck.getVector<double>("row"), m.row(2).transpose());
  EXPECT_EQ(ck.getVector<double>("scaled"), 2.0 * m.col(0));
}

TEST(Checkpoint, GettersRefuseMissingSectionsAndOtherTypes) {
  const Checkpoint ck = Checkpoint::parse(sampleCheckpoint().serialize(), "run/ck.bin");
  try {
    ck.getVector<float>("policy/params");
    FAIL();
  } catch (const CheckpointError& e) {
    EXPECT_STREQ(e.what(), "checkpoint 'run/ck.bin': missing section 'policy/params'");
  }
  try {
    ck.getVector<float>("vd");  // a double vector: no silent conversion
    FAIL();
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("'vd' holds double matrix, asked for float matrix"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(ck.getInt("variant"), CheckpointError);
  EXPECT_THROW(ck.getVector<float>("mf"), CheckpointError);  // 3 x 5 is not a vector
  std::mt19937_64 rng;
  EXPECT_THROW(ck.getRng("updates", rng), CheckpointError);
}

TEST(Checkpoint, ShapeAndMetadataMismatchesNameWhatDiffers) {
  Checkpoint ck;
  ck.putMatrix("policy/W0", Eigen::MatrixXf::Zero(100, 6));
  ck.putInt("meta/observation_size", 4);
  ck.putInt("meta/policy_input_size", 6);
  const Checkpoint in = Checkpoint::parse(ck.serialize(), "pre/ck.bin");
  EXPECT_NO_THROW(in.requireShape("policy/W0", 100, 6, "policy layer 0 weights"));
  EXPECT_NO_THROW(in.requireInt("meta/observation_size", 4, "observation size"));
  try {
    in.requireShape("policy/W0", 100, 5, "policy layer 0 weights", "(observation 4 + z 1)");
    FAIL();
  } catch (const CheckpointError& e) {
    EXPECT_STREQ(e.what(),
                 "checkpoint 'pre/ck.bin': policy layer 0 weights is 100 x 6 in the checkpoint, expected "
                 "100 x 5 (observation 4 + z 1) (section 'policy/W0')");
  }
  try {
    in.requireInt("meta/policy_input_size", 5, "policy input size", "(observation 4 + z 1)");
    FAIL();
  } catch (const CheckpointError& e) {
    EXPECT_STREQ(e.what(),
                 "checkpoint 'pre/ck.bin': policy input size is 6 in the checkpoint, expected 5 "
                 "(observation 4 + z 1) (section 'meta/policy_input_size')");
  }
  EXPECT_THROW(in.requireShape("meta/observation_size", 1, 1, "x"), CheckpointError);
}

TEST(Checkpoint, NonFiniteValuesAreRefusedWhenAsked) {
  Checkpoint ck;
  Eigen::VectorXf v = Eigen::VectorXf::Ones(5);
  v(3) = std::numeric_limits<float>::quiet_NaN();
  try {
    ck.putVector("policy/params", v, /*require_finite=*/true);
    FAIL();
  } catch (const CheckpointError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("non-finite"), std::string::npos) << msg;
    EXPECT_NE(msg.find("index 3 of section 'policy/params'"), std::string::npos) << msg;
  }
  EXPECT_FALSE(ck.has("policy/params"));
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(2, 2);
  m(1, 0) = -std::numeric_limits<double>::infinity();
  EXPECT_THROW(ck.putMatrix("critic/W", m, true), CheckpointError);
  EXPECT_FALSE(ck.has("critic/W"));
  // Not asked: stored bit for bit (e.g. a log-probability of -inf).
  ck.putMatrix("critic/W", m);
  EXPECT_EQ(ck.getMatrix<double>("critic/W")(1, 0), -std::numeric_limits<double>::infinity());
}

// Writes a good checkpoint A at `path`, then puts `bad` in place of a second write and checks that reading
// it is refused with `expected` in the message. Then restores A and checks it is still what was written.
void expectRefused(const fs::path& path, const std::string& bad, const std::string& expected) {
  const fs::path bad_path = path.string() + ".bad";
  writeBytes(bad_path, bad);
  const std::string before = readBytes(bad_path);
  try {
    Checkpoint::read(bad_path.string());
    ADD_FAILURE() << "accepted a bad file, expected: " << expected;
  } catch (const CheckpointError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(expected), std::string::npos) << msg;
    EXPECT_NE(msg.find(bad_path.string()), std::string::npos) << msg;  // names the file
  }
  EXPECT_EQ(readBytes(bad_path), before);  // reading modifies nothing
}

TEST_F(CheckpointFiles, TruncatedFlippedForeignAndFutureFilesAreRefused) {
  const fs::path path = dir_ / "ck.bin";
  const Checkpoint good = sampleCheckpoint();
  good.write(path.string());
  const std::string image = readBytes(path);
  ASSERT_GT(image.size(), 200u);

  for (std::size_t cut : {std::size_t{0}, std::size_t{5}, std::size_t{8}, std::size_t{27}, std::size_t{28},
                          image.size() / 2, image.size() - 5, image.size() - 1})
    expectRefused(path, image.substr(0, cut), "truncated");
  for (std::size_t at : {std::size_t{40}, image.size() / 2, image.size() - 2}) {
    std::string flipped = image;
    flipped[at] = static_cast<char>(flipped[at] ^ 0x10);
    expectRefused(path, flipped, "checksum mismatch");
  }
  std::string foreign = image;
  foreign[0] = 'X';
  expectRefused(path, foreign, "not a skillspace checkpoint (wrong magic number)");
  expectRefused(path, "hello, this is a text file and certainly not a checkpoint", "wrong magic");
  expectRefused(path, image + "extra", "more than the header announces");

  // A file from a future format (version 2) with a valid checksum.
  std::string future = image.substr(0, image.size() - 4);
  future[8] = 2;
  const std::uint32_t crc = crc32(future.data(), future.size());
  for (int i = 0; i < 4; ++i) future.push_back(static_cast<char>((crc >> (8 * i)) & 0xFF));
  expectRefused(path, future, "format version 2 found, this build supports version 1");

  // The good checkpoint at `path` is untouched and still loads.
  EXPECT_EQ(readBytes(path), image);
  EXPECT_EQ(Checkpoint::read(path.string()).serialize(), image);
}

TEST_F(CheckpointFiles, FailedReadOverAnExistingCheckpointLeavesItAsItWas) {
  // A corrupt checkpoint at the path a run resumes from: refused, and the file keeps its bytes.
  const fs::path path = dir_ / "ck.bin";
  sampleCheckpoint().write(path.string());
  std::string image = readBytes(path);
  image[image.size() / 3] ^= 0x01;
  writeBytes(path, image);
  EXPECT_THROW(Checkpoint::read(path.string()), CheckpointError);
  EXPECT_EQ(readBytes(path), image);
}

TEST_F(CheckpointFiles, FailedWriteLeavesThePreviousCheckpointAndNoTemporaryFile) {
  const fs::path path = dir_ / "ck.bin";
  sampleCheckpoint().write(path.string());
  const std::string image = readBytes(path);
  Checkpoint next = sampleCheckpoint();
  next.putInt("updates", 2);
  // Writing fails part-way: the file size limit (EFBIG, even for root) is below the checkpoint's size.
  {
    struct rlimit old_limit {};
    ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old_limit), 0);
    struct rlimit small = old_limit;
    small.rlim_cur = 64;
    void (*old_handler)(int) = std::signal(SIGXFSZ, SIG_IGN);
    ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
    std::string what;
    try {
      next.write(path.string());
    } catch (const CheckpointError& e) {
      what = e.what();
    }
    ::setrlimit(RLIMIT_FSIZE, &old_limit);
    std::signal(SIGXFSZ, old_handler);
    EXPECT_NE(what.find("writing"), std::string::npos) << "no error, or the wrong one: " << what;
    EXPECT_NE(what.find("unchanged"), std::string::npos) << what;
  }
  EXPECT_EQ(readBytes(path), image);
  EXPECT_EQ(test::listDir(dir_), (std::vector<std::string>{"ck.bin"}));  // the temporary was removed
  // The rename fails (the target is a directory): no temporary is left either.
  const fs::path blocked = dir_ / "blocked.bin";
  fs::create_directories(blocked / "inside");
  EXPECT_THROW(next.write(blocked.string()), CheckpointError);
  EXPECT_EQ(test::listDir(dir_), (std::vector<std::string>{"blocked.bin", "ck.bin"}));
  // A write into a directory that does not exist fails cleanly too.
  EXPECT_THROW(next.write((dir_ / "no" / "such" / "dir" / "ck.bin").string()), CheckpointError);
}

TEST_F(CheckpointFiles, CrashBetweenWriteAndRenameLeavesThePreviousCheckpointValid) {
  const fs::path path = dir_ / "ck.bin";
  const Checkpoint first = sampleCheckpoint();
  first.write(path.string());
  const std::string image = readBytes(path);

  // The crashed second write: a half-written temporary file next to the checkpoint, never renamed.
  Checkpoint second = sampleCheckpoint();
  second.putInt("updates", 99);
  const std::string next = second.serialize();
  writeBytes(dir_ / ".skillspace-crashed0.tmp", next.substr(0, next.size() / 2));
  // A file of the user's with the name the old writer used for its temporary.
  writeBytes(path.string() + ".tmp", "the user's own file");

  EXPECT_EQ(readBytes(path), image);
  const Checkpoint resumed = Checkpoint::read(path.string());
  EXPECT_EQ(resumed.getInt("updates"), -1234567890123LL);
  // The next write succeeds beside the stale temporary and leaves no temporary of its own.
  second.write(path.string());
  EXPECT_EQ(Checkpoint::read(path.string()).getInt("updates"), 99);
  EXPECT_EQ(readBytes(path.string() + ".tmp"), "the user's own file");
  EXPECT_EQ(test::listDir(dir_), (std::vector<std::string>{".skillspace-crashed0.tmp", "ck.bin", "ck.bin.tmp"}));
}

TEST_F(CheckpointFiles, OverwriteReplacesTheWholeFile) {
  const fs::path path = dir_ / "ck.bin";
  sampleCheckpoint().write(path.string());
  Checkpoint small;
  small.putInt("updates", 1);
  small.write(path.string());
  EXPECT_EQ(readBytes(path), small.serialize());
  EXPECT_EQ(Checkpoint::read(path.string()).sectionNames(), std::vector<std::string>{"updates"});
}

TEST(Checkpoint, ReadingAMissingFileNamesIt) {
  try {
    Checkpoint::read("/nonexistent/dir/ck.bin");
    FAIL();
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("'/nonexistent/dir/ck.bin': cannot open"), std::string::npos)
        << e.what();
  }
}

TEST(Checkpoint, BadSectionNamesAreRefused) {
  Checkpoint ck;
  EXPECT_THROW(ck.putInt("", 1), CheckpointError);
  EXPECT_THROW(ck.putInt(std::string(5000, 'x'), 1), CheckpointError);
}

}  // namespace
}  // namespace skillspace::agent
