// renderScene (dynamics/render.h): a PNG for one scene when gnuplot exists; clear errors otherwise; no
// file but the target is ever written or removed (the script and gnuplot's messages are scratch in a
// private temporary directory), and a target directory whose name a shell would interpret is harmless.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "dynamics/render.h"
#include "gnuplot_test_util.h"
#include "reports/atomic_file.h"
#include "reports/gnuplot.h"
#include "reports/process.h"

namespace skillspace::dynamics {
namespace {

namespace fs = std::filesystem;
using reports::readFile;
using reports::writeFileAtomic;
using test::freshDir;
using test::isPng;
using test::listDir;

TEST(Render, WritesANonEmptyPngForAScene) {
  if (!isGnuplotAvailable()) GTEST_SKIP() << "gnuplot not on PATH";
  const fs::path dir = fs::temp_directory_path() / ("skillspace_render_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path png = dir / "l-wall.png";
  RenderOptions o;
  o.block_path = {{0.32, 0.0, 0.025}, {0.4, 0.02, 0.025}, {0.5, 0.0, 0.025}};
  o.end_effector_path = {{0.3, 0.0, 0.1}, {0.4, 0.0, 0.08}};
  renderScene("l-wall", png, o);
  ASSERT_TRUE(fs::exists(png));
  EXPECT_GT(fs::file_size(png), 1000u);
  EXPECT_FALSE(fs::exists(dir / "l-wall.gp"));  // the script is removed unless keep_script
  fs::remove_all(dir);
}

TEST(Render, UnknownSceneNamesTheKnownScenes) {
  try {
    renderScene("no-such-scene", fs::temp_directory_path() / "x.png");
    FAIL() << "expected RenderError";
  } catch (const RenderError& e) {
    EXPECT_NE(std::string(e.what()).find("push-to-goal"), std::string::npos) << e.what();
  }
}

TEST(Render, MissingGnuplotIsAClearError) {
  RenderOptions o;
  o.gnuplot = "/nonexistent/gnuplot";
  const fs::path png = fs::temp_directory_path() / ("skillspace_render_missing_" + std::to_string(::getpid()) + ".png");
  try {
    renderScene("lift", png, o);
    FAIL() << "expected RenderError";
  } catch (const RenderError& e) {
    EXPECT_NE(std::string(e.what()).find("gnuplot"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(png));
  EXPECT_FALSE(fs::exists(fs::path(png).replace_extension(".gp")));
}

using RenderWithGnuplot = test::WithGnuplot;

// The old renderer wrote DIR/scene.gp and DIR/scene.err beside DIR/scene.png and then deleted them.
TEST_F(RenderWithGnuplot, FilesBesideTheTargetAreLeftAlone) {
  const fs::path dir = freshDir("render_beside");
  test::writeUserFiles(dir);
  writeFileAtomic(dir / "scene.png", "an older picture");
  renderScene("push-to-goal", dir / "scene.png");
  test::expectUserFilesKept(dir);
  fs::remove_all(dir);
}

// The old renderer made gnuplot overwrite its own script when the target was named *.gp.
TEST_F(RenderWithGnuplot, ATargetNamedLikeAScriptGetsThePicture) {
  const fs::path dir = freshDir("render_gp_name");
  renderScene("lift", dir / "pic.gp");
  EXPECT_TRUE(isPng(dir / "pic.gp"));
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"pic.gp"});
  fs::remove_all(dir);
}

TEST_F(RenderWithGnuplot, KeepScriptWritesItBesideThePicture) {
  const fs::path dir = freshDir("render_keep");
  RenderOptions o;
  o.keep_script = true;
  renderScene("lift", dir / "lift.png", o);
  EXPECT_TRUE(isPng(dir / "lift.png"));
  EXPECT_EQ(readFile(dir / "lift.gp").rfind("# skillspace scene picture", 0), 0u);
  EXPECT_EQ(listDir(dir), (std::vector<std::string>{"lift.gp", "lift.png"}));
  EXPECT_THROW(renderScene("lift", dir / "pic.gp", o), RenderError);  // the picture would be the script
  EXPECT_EQ(listDir(dir), (std::vector<std::string>{"lift.gp", "lift.png"}));
  fs::remove_all(dir);
}

TEST_F(RenderWithGnuplot, ADirectoryWithShellCharactersIsJustAName) {
  const fs::path base = freshDir("render_hostile");
  const fs::path dir = base / test::kHostileName;
  renderScene("push-to-goal", dir / "scene's $(view).png");  // the directory is created
  EXPECT_TRUE(isPng(dir / "scene's $(view).png"));
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"scene's $(view).png"});
  EXPECT_TRUE(test::injectedFiles(base).empty());
  fs::remove_all(base);
}

// gnuplot failing is not the user's input (a GnuplotError, exit 1 at the CLI); its message is in the
// error; the earlier picture stays, and neither the target's directory nor $TMPDIR keeps anything.
TEST_F(RenderWithGnuplot, FailingGnuplotKeepsTheEarlierPictureAndLeavesNoScratch) {
  const fs::path dir = freshDir("render_fail");
  const fs::path tmp = freshDir("render_fail_tmpdir");
  const fs::path fake = test::writeFailingGnuplot(freshDir("render_fail_bin"));
  writeFileAtomic(dir / "scene.png", "an older picture");
  const char* old_tmpdir = std::getenv("TMPDIR");
  const std::string saved = old_tmpdir ? old_tmpdir : "";
  ::setenv("TMPDIR", tmp.c_str(), 1);
  RenderOptions o;
  o.gnuplot = fake.string();
  try {
    renderScene("lift", dir / "scene.png", o);
    ADD_FAILURE() << "expected GnuplotError";
  } catch (const reports::GnuplotError& e) {
    EXPECT_NE(std::string(e.what()).find("fake gnuplot: cannot draw"), std::string::npos) << e.what();
  }
  if (old_tmpdir) ::setenv("TMPDIR", saved.c_str(), 1);
  else ::unsetenv("TMPDIR");
  EXPECT_EQ(readFile(dir / "scene.png"), "an older picture");
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"scene.png"});
  EXPECT_TRUE(listDir(tmp).empty());
  fs::remove_all(dir);
  fs::remove_all(tmp);
  fs::remove_all(fake.parent_path());
}

// Refused before anything is drawn, and nothing is left: not DIR.gp, not ./.gp (the old renderer's
// script names for these), and a FIFO (or /dev/null) is not replaced by a picture.
TEST(Render, AnOutputPathThatIsNoFileIsRefusedAndLeavesNothing) {
  const fs::path dir = freshDir("render_no_file");
  fs::create_directories(dir / "sub");
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
  const fs::path dot_gp = fs::current_path() / ".gp";  // what the old renderer left for an empty path
  const bool dot_gp_before = fs::exists(dot_gp);
  for (const fs::path& out : {dir / "sub", dir / "sub" / "", fs::path(), dir / "fifo"}) {
    try {
      renderScene("lift", out);
      ADD_FAILURE() << "expected RenderError for \"" << out.string() << "\"";
    } catch (const RenderError& e) {
      EXPECT_NE(std::string(e.what()).find(out.empty() ? "empty" : out.string()), std::string::npos) << e.what();
    }
  }
  EXPECT_EQ(listDir(dir), (std::vector<std::string>{"fifo", "sub"}));
  EXPECT_TRUE(listDir(dir / "sub").empty());
  EXPECT_TRUE(fs::is_fifo(dir / "fifo"));
  if (!dot_gp_before) {
    EXPECT_FALSE(fs::exists(dot_gp));
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace skillspace::dynamics
