// The CSV writer and reader: round trip (numbers exact, quoting), atomic writes, malformed files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "gnuplot_test_util.h"
#include "reports/atomic_file.h"
#include "reports/csv.h"
#include "reports/run_directory.h"

namespace fs = std::filesystem;
using namespace skillspace::reports;

namespace {
fs::path tempDir(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("skillspace_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}
}  // namespace

TEST(Csv, RoundTripKeepsEveryValueExactly) {
  const fs::path d = tempDir("csv");
  const std::vector<double> xs = {0.1, 1.0 / 3.0, -2.5e-300, 1e300, 0.0, 123456789.125};
  {
    CsvWriter w(d / "a.csv", {"name", "i", "x"});
    for (std::size_t k = 0; k < xs.size(); ++k) w.row({std::string(k % 2 ? "plain" : "with,comma \"q\""), (long long)k, xs[k]});
    w.close();
  }
  const CsvTable t = readCsv(d / "a.csv");
  ASSERT_EQ(t.header, (std::vector<std::string>{"name", "i", "x"}));
  ASSERT_EQ(t.rows.size(), xs.size());
  for (std::size_t k = 0; k < xs.size(); ++k) {
    EXPECT_EQ(t.rows[k][0], k % 2 ? "plain" : "with,comma \"q\"");
    EXPECT_EQ(std::stoll(t.rows[k][1]), (long long)k);
    EXPECT_EQ(std::stod(t.rows[k][2]), xs[k]);
  }
  fs::remove_all(d);
}

TEST(Csv, NonFiniteNumbersAreWrittenAsWords) {
  EXPECT_EQ(formatNumber(std::nan("")), "nan");
  EXPECT_EQ(formatNumber(-INFINITY), "-inf");
  EXPECT_EQ(formatNumber(0.5), "0.5");
}

TEST(Csv, RowOfWrongWidthIsRefused) {
  const fs::path d = tempDir("csvw");
  CsvWriter w(d / "b.csv", {"a", "b"});
  EXPECT_THROW(w.row({1.0}), std::logic_error);
  fs::remove_all(d);
}

TEST(Csv, UnclosedWriterLeavesNoFileAndKeepsTheEarlierOne) {
  const fs::path d = tempDir("csvu");
  {
    CsvWriter w(d / "c.csv", {"a"});
    w.row({1.0});
    w.close();
  }
  {
    CsvWriter w(d / "c.csv", {"a"});
    w.row({2.0});
    // destroyed without close(): as if the run stopped early
  }
  const CsvTable t = readCsv(d / "c.csv");
  ASSERT_EQ(t.rows.size(), 1u);
  EXPECT_EQ(t.rows[0][0], "1");
  EXPECT_EQ(skillspace::test::listDir(d), std::vector<std::string>{"c.csv"});  // no temporary stays behind
  fs::remove_all(d);
}

TEST(Csv, MalformedFileNamesTheLine) {
  const fs::path d = tempDir("csvm");
  writeFileAtomic(d / "m.csv", "a,b\n1,2\n3\n");
  try {
    readCsv(d / "m.csv");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("m.csv:3"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}

TEST(RunDirectory, RefusesToOverwriteAnEarlierRunWithoutForce) {
  const fs::path d = tempDir("rundir");
  prepareRunDirectory(d, false);  // empty directory: fine
  writeFileAtomic(d / "config.toml", "x = 1\n");
  EXPECT_THROW(prepareRunDirectory(d, false), RunDirectoryError);
  EXPECT_NO_THROW(prepareRunDirectory(d, true));
  EXPECT_EQ(readFile(d / "config.toml"), "x = 1\n");  // --force replaces files one by one, later
  fs::remove_all(d);
}

TEST(RunDirectory, ManifestRoundTrips) {
  RunManifest m;
  m.study = "pointmass-random";
  m.seeds = {0, 3};
  m.threads = 2;
  m.status = "success";
  m.outputs = {"episodes.csv"};
  const RunManifest r = manifestFromJson(toJson(m), "m.json");
  EXPECT_EQ(r.study, m.study);
  EXPECT_EQ(r.seeds, m.seeds);
  EXPECT_EQ(r.threads, 2);
  EXPECT_EQ(r.outputs, m.outputs);
  EXPECT_THROW(manifestFromJson("{not json", "m.json"), std::runtime_error);
}
