// renderScene (dynamics/render.h): a PNG for one scene when gnuplot exists; clear errors otherwise.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>

#include "dynamics/render.h"

namespace skillspace::dynamics {
namespace {

namespace fs = std::filesystem;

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
  std::error_code ec;
  fs::remove(fs::path(png).replace_extension(".gp"), ec);
}

}  // namespace
}  // namespace skillspace::dynamics
