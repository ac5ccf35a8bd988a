// Starting programs without a shell (reports/process.h), output beside its target under a temporary name
// (reports::PendingFile, reports/atomic_file.h), and gnuplot through them (reports/gnuplot.h,
// reports/figures.h): a run directory whose name a shell would interpret gets every figure and runs nothing.
#include <gtest/gtest.h>

#include <sys/stat.h>

#include <algorithm>
#include <filesystem>

#include "gnuplot_test_util.h"
#include "reports/atomic_file.h"
#include "reports/figures.h"
#include "reports/gnuplot.h"
#include "reports/process.h"

namespace skillspace::reports {
namespace {

namespace fs = std::filesystem;
using test::freshDir;
using test::injectedFiles;
using test::kHostileName;
using test::listDir;
using test::makeHostileDir;

TEST(Process, FindExecutableSearchesPath) {
  const fs::path sh = findExecutable("sh");
  ASSERT_FALSE(sh.empty());
  EXPECT_EQ(sh.filename(), "sh");
  EXPECT_EQ(findExecutable(sh.string()), sh);  // a name with '/' is taken as it is
  EXPECT_TRUE(findExecutable("skillspace-no-such-program").empty());
  EXPECT_TRUE(findExecutable("/nonexistent/gnuplot").empty());
  EXPECT_TRUE(findExecutable("").empty());
  EXPECT_FALSE(gnuplotAvailable("/nonexistent/gnuplot"));
}

TEST(Process, ArgumentsReachTheProgramAsGiven) {
  const fs::path base = freshDir("process_args");
  const fs::path dir = makeHostileDir(base);
  const ProcessResult r = runProcess({"printf", "%s|%s", kHostileName, "$HOME `id` *"}, dir);
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.output, kHostileName + "|$HOME `id` *");
  EXPECT_TRUE(injectedFiles(base).empty());
  fs::remove_all(base);
}

TEST(Process, RunsInTheWorkingDirectoryAndCapturesStderrAndExitCode) {
  const fs::path base = freshDir("process_cwd");
  const fs::path dir = makeHostileDir(base);
  const ProcessResult pwd = runProcess({"pwd"}, dir);
  EXPECT_EQ(pwd.exit_code, 0);
  EXPECT_EQ(pwd.output, fs::canonical(dir).string() + "\n");
  const ProcessResult ls = runProcess({"ls", "no such file"}, dir);
  EXPECT_NE(ls.exit_code, 0);
  EXPECT_NE(ls.output.find("no such file"), std::string::npos) << ls.output;  // ls's stderr
  fs::remove_all(base);
}

TEST(Process, AProgramThatCannotStartIsAnError) {
  EXPECT_THROW(runProcess({"skillspace-no-such-program"}), std::runtime_error);
  EXPECT_THROW(runProcess({"pwd"}, "/nonexistent/directory"), std::runtime_error);
}

TEST(Process, TemporaryDirectoryIsPrivateAndRemoved) {
  fs::path kept;
  {
    TemporaryDirectory scratch("skillspace-test");
    kept = scratch.path();
    ASSERT_TRUE(fs::is_directory(kept));
    EXPECT_TRUE(kept.is_absolute());
    struct stat st {};
    ASSERT_EQ(::stat(kept.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0700u);
    writeFileAtomic(kept / "scratch.txt", "x");
  }
  EXPECT_FALSE(fs::exists(kept));
}

TEST(PendingFile, ReplacesTheTargetOnlyOnCommit) {
  const fs::path dir = freshDir("pending");
  const fs::path target = dir / "figure.png";
  writeFileAtomic(target, "old");
  {
    PendingFile p(target);
    EXPECT_EQ(p.path().parent_path(), dir);
    EXPECT_NE(p.path(), target);
    writeFileAtomic(p.path(), "abandoned");
  }
  EXPECT_EQ(readFile(target), "old");
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"figure.png"});
  {
    PendingFile a(target), b(target);  // unique names: two writers never share a temporary
    EXPECT_NE(a.path(), b.path());
    writeFileAtomic(a.path(), "new");
    a.commit();
  }
  EXPECT_EQ(readFile(target), "new");
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"figure.png"});
  EXPECT_THROW(PendingFile(dir / "missing" / "x.png"), std::runtime_error);
  fs::remove_all(dir);
}

// removeLeftoverTemporaries removes what a killed PendingFile's process left (its exact names) and nothing else:
// not a near-miss name, a user's file, a symlink or a directory with a temporary's name, nor a file in a
// sub-directory.
TEST(PendingFile, LeftoverTemporariesAreRemovedAndNothingElse) {
  const fs::path dir = freshDir("leftover");
  fs::create_directories(dir / "sub");
  writeFileAtomic(dir / "summary.md", "kept");
  for (const char* name : {".skillspace-abc.tmp", ".skillspace-abcd123!.tmp", ".skillspace-abcd12345.tmp",
                           "skillspace-abcd1234.tmp", ".skillspace-abcd1234.tmpx", "summary.md.tmp"})
    writeFileAtomic(dir / name, "the user's");
  writeFileAtomic(dir / "sub" / ".skillspace-Sub01234.tmp", "in a sub-directory");
  fs::create_directory(dir / ".skillspace-Dir01234.tmp");
  fs::create_symlink(dir / "summary.md", dir / ".skillspace-Lnk01234.tmp");
  writeFileAtomic(dir / ".skillspace-aZ09bY18.tmp", "left by a killed writer");
  std::string pending_name;
  {
    PendingFile p(dir / "figure.png");  // the name a real PendingFile takes matches
    pending_name = p.path().filename().string();
    const auto removed = removeLeftoverTemporaries(dir);
    std::vector<std::string> names;
    for (const auto& r : removed) names.push_back(r.filename().string());
    std::sort(names.begin(), names.end());
    std::vector<std::string> expected = {".skillspace-aZ09bY18.tmp", pending_name};
    std::sort(expected.begin(), expected.end());
    EXPECT_EQ(names, expected);
  }
  EXPECT_EQ(listDir(dir), (std::vector<std::string>{".skillspace-Dir01234.tmp", ".skillspace-Lnk01234.tmp",
                                                    ".skillspace-abc.tmp", ".skillspace-abcd123!.tmp",
                                                    ".skillspace-abcd1234.tmpx", ".skillspace-abcd12345.tmp",
                                                    "skillspace-abcd1234.tmp", "sub", "summary.md",
                                                    "summary.md.tmp"}));
  EXPECT_EQ(readFile(dir / "summary.md"), "kept");
  EXPECT_TRUE(fs::exists(dir / "sub" / ".skillspace-Sub01234.tmp"));
  EXPECT_TRUE(removeLeftoverTemporaries(dir / "missing").empty());
  fs::remove_all(dir);
}

// writeFileAtomic and AtomicOfstream write through a unique temporary: a user's file named "<path>.tmp" is
// not touched, two writers of one path at once do not share a temporary, and nothing is left behind.
TEST(AtomicOfstream, TwoWritersOfOnePathDoNotShareATemporary) {
  const fs::path dir = freshDir("atomic_two");
  const fs::path target = dir / "summary.md";
  writeFileAtomic(target.string() + ".tmp", "the user's own file");
  {
    AtomicOfstream a(target), b(target);
    a.stream() << "from a";
    b.stream() << "from b, longer";
    a.commit();
    EXPECT_EQ(readFile(target), "from a");
    b.commit();
  }
  EXPECT_EQ(readFile(target), "from b, longer");
  EXPECT_EQ(readFile(target.string() + ".tmp"), "the user's own file");
  writeFileAtomic(target, "third");
  EXPECT_EQ(readFile(target), "third");
  EXPECT_EQ(listDir(dir), (std::vector<std::string>{"summary.md", "summary.md.tmp"}));
  {
    AtomicOfstream c(target);
    c.stream() << "abandoned";
  }
  EXPECT_EQ(readFile(target), "third");
  EXPECT_EQ(listDir(dir), (std::vector<std::string>{"summary.md", "summary.md.tmp"}));
  EXPECT_THROW(AtomicOfstream(dir / "missing" / "x.md"), std::runtime_error);
  fs::remove_all(dir);
}

using Gnuplot = test::WithGnuplot;

// A figure in a directory named to break out of the shell quoting of the old `cd '<dir>' && gnuplot`.
TEST_F(Gnuplot, RenderFigureInADirectoryWithShellCharacters) {
  const fs::path base = freshDir("figure_hostile");
  const fs::path dir = makeHostileDir(base);
  writeFileAtomic(dir / "data.csv", "x,y\n0,1\n1,3\n2,2\n");
  const auto written = renderFigure(dir, "curve", "plot 'data.csv' using 1:2 with lines title 'y'\n");
  EXPECT_EQ(written, (std::vector<std::string>{"curve.gp", "curve.png", "curve.svg"}));
  for (const char* f : {"curve.png", "curve.svg"}) EXPECT_GT(fs::file_size(dir / f), 100u) << f;
  EXPECT_TRUE(test::isPng(dir / "curve.png"));
  // Nothing but the figure's files: no temporaries, no stderr logs.
  EXPECT_EQ(listDir(dir), (std::vector<std::string>{"curve.gp", "curve.png", "curve.svg", "data.csv"}));
  EXPECT_TRUE(injectedFiles(base).empty());
  fs::remove_all(base);
}

TEST_F(Gnuplot, AFailingScriptNamesGnuplotsErrorAndKeepsTheEarlierFigure) {
  const fs::path base = freshDir("figure_fail");
  const fs::path dir = makeHostileDir(base);
  writeFileAtomic(dir / "curve.png", "earlier figure");
  try {
    renderFigure(dir, "curve", "this_is_no_gnuplot_command\n");
    FAIL() << "expected GnuplotError";
  } catch (const GnuplotError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("curve.gp"), std::string::npos) << what;
    EXPECT_NE(what.find("this_is_no_gnuplot_command"), std::string::npos) << what;  // gnuplot's own message
  }
  EXPECT_EQ(readFile(dir / "curve.png"), "earlier figure");
  EXPECT_EQ(listDir(dir), (std::vector<std::string>{"curve.gp", "curve.png"}));
  fs::remove_all(base);
}

TEST_F(Gnuplot, PlotToFileReadsRelativeNamesFromTheOutputsDirectory) {
  const fs::path dir = freshDir("plot_to_file");
  TemporaryDirectory scratch;
  writeFileAtomic(dir / "points.csv", "0,0\n1,1\n");
  writeFileAtomic(scratch.path() / "s.gp", "set datafile separator ','\nplot 'points.csv' with points\n");
  plotToFile(scratch.path() / "s.gp", "pngcairo size 200,100", dir / "out.png");
  EXPECT_TRUE(test::isPng(dir / "out.png"));
  EXPECT_EQ(listDir(dir), (std::vector<std::string>{"out.png", "points.csv"}));
  EXPECT_THROW(plotToFile(scratch.path() / "s.gp", "pngcairo", dir / "out.png", "/nonexistent/gnuplot"), GnuplotError);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace skillspace::reports
