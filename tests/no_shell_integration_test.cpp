// The `skillspace` executable with output paths that a shell would interpret, and `render`'s promise to
// touch no file but its target (reports/gnuplot.h, dynamics/render.h). The binary is started through
// reports::runProcess, an argument vector without a shell, so each test's path reaches it byte for byte.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "gnuplot_test_util.h"
#include "reports/atomic_file.h"
#include "reports/gnuplot.h"
#include "reports/process.h"

namespace skillspace {
namespace {

namespace fs = std::filesystem;
using reports::readFile;
using reports::writeFileAtomic;
using test::freshDir;
using test::injectedFiles;
using test::isPng;
using test::kHostileName;
using test::listDir;

// Runs the binary with `args` in `cwd`; the exit code and what it printed.
reports::ProcessResult skillspace(std::vector<std::string> args, const fs::path& cwd) {
  args.insert(args.begin(), SKILLSPACE_BINARY);
  return reports::runProcess(args, cwd);
}

using NoShell = test::WithGnuplot;

// A tiny two-goal run into base/<name>, started in base: exit 0, every figure, nothing else run or left.
void expectRunWritesEveryFigure(const std::string& name) {
  const fs::path base = freshDir("cli_hostile_run");
  const fs::path out = base / name;
  const auto r = skillspace({"run", "two-goal", "--seeds", "0", "--set", "env_steps=600", "--set", "eval_period=300",
                             "--set", "eval_rollouts=2", "--quiet", "--out", out.string()},
                            base);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto manifest = nlohmann::json::parse(readFile(out / "manifest.json"));
  EXPECT_EQ(manifest["status"], "success");
  std::set<std::string> outputs;
  for (const auto& f : manifest["outputs"]) outputs.insert(f.get<std::string>());
  int figures = 0;
  for (const auto& f : outputs) {
    if (fs::path(f).extension() != ".gp") continue;
    ++figures;
    const std::string stem = fs::path(f).stem().string();
    for (const char* ext : {".png", ".svg"}) {
      EXPECT_TRUE(outputs.count(stem + ext)) << stem << ext << " is not in the manifest";
      EXPECT_GT(fs::file_size(out / (stem + ext)), 100u) << stem << ext;
    }
  }
  EXPECT_GE(figures, 3);  // trajectories_<variant>, returns, inference_error
  for (const auto& file : listDir(out)) {
    EXPECT_EQ(file.find(".tmp"), std::string::npos) << file;
    EXPECT_EQ(file.find(".log"), std::string::npos) << file;
    EXPECT_NE(file.rfind(".skillspace-", 0), 0u) << file;
  }
  EXPECT_TRUE(injectedFiles(base).empty());
  EXPECT_EQ(listDir(base), std::vector<std::string>{name});
  fs::remove_all(base);
}

// The old figures ran `cd '<dir>' && gnuplot ...` through a shell: this name broke out of the quotes and
// ran `touch INJECTED`, and a plain "it's" failed the run after training, with an empty reason.
// The name holds a newline too: config.toml's first line, a comment naming the run directory, writes it as
// \n (experiments/cli.cpp), so the config stays valid TOML.
TEST_F(NoShell, RunWithAHostileOutDirectoryWritesEveryFigure) { expectRunWritesEveryFigure(kHostileName); }

TEST_F(NoShell, RenderKeepsTheFilesBesideItsTarget) {
  const fs::path dir = freshDir("cli_render_beside");
  test::writeUserFiles(dir);
  const auto r = skillspace({"render", "push-to-goal", "--out", (dir / "scene.png").string()}, dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  test::expectUserFilesKept(dir);
  fs::remove_all(dir);
}

TEST_F(NoShell, RenderRefusesADirectoryOrAnEmptyNameAndLeavesNothing) {
  const fs::path base = freshDir("cli_render_refused");
  fs::create_directories(base / "pictures");
  const auto dir = skillspace({"render", "push-to-goal", "--out", (base / "pictures").string()}, base);
  EXPECT_EQ(dir.exit_code, 2) << dir.output;
  EXPECT_NE(dir.output.find((base / "pictures").string()), std::string::npos) << dir.output;
  const auto empty = skillspace({"render", "push-to-goal", "--out", ""}, base);
  EXPECT_EQ(empty.exit_code, 2) << empty.output;
  EXPECT_NE(empty.output.find("empty"), std::string::npos) << empty.output;
  EXPECT_EQ(listDir(base), std::vector<std::string>{"pictures"});  // no pictures.gp, no ./.gp
  EXPECT_TRUE(listDir(base / "pictures").empty());
  fs::remove_all(base);
}

TEST_F(NoShell, RenderToANameEndingInGpWritesThePicture) {
  const fs::path base = freshDir("cli_render_gp");
  const auto r = skillspace({"render", "lift", "--out", "pic.gp"}, base);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(isPng(base / "pic.gp"));
  EXPECT_EQ(listDir(base), std::vector<std::string>{"pic.gp"});
  fs::remove_all(base);
}

TEST_F(NoShell, RenderIntoAHostileDirectory) {
  const fs::path base = freshDir("cli_render_hostile");
  const fs::path png = base / kHostileName / "scene.png";
  const auto r = skillspace({"render", "lift", "--out", png.string()}, base);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(isPng(png));
  EXPECT_EQ(listDir(png.parent_path()), std::vector<std::string>{"scene.png"});
  EXPECT_TRUE(injectedFiles(base).empty());
  fs::remove_all(base);
}

// A gnuplot that fails is not the user's input: exit 1, gnuplot's message shown, the old picture kept.
TEST_F(NoShell, RenderWithAFailingGnuplotExits1AndKeepsThePicture) {
  const fs::path base = freshDir("cli_render_fail");
  const fs::path bin = base / "bin", dir = base / "out";
  fs::create_directories(bin);
  fs::create_directories(dir);
  test::writeFailingGnuplot(bin);
  writeFileAtomic(dir / "scene.png", "an older picture");
  const std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  ::setenv("PATH", (bin.string() + ":" + path).c_str(), 1);
  const auto r = skillspace({"render", "lift", "--out", (dir / "scene.png").string()}, base);
  ::setenv("PATH", path.c_str(), 1);
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("fake gnuplot: cannot draw"), std::string::npos) << r.output;
  EXPECT_EQ(readFile(dir / "scene.png"), "an older picture");
  EXPECT_EQ(listDir(dir), std::vector<std::string>{"scene.png"});
  fs::remove_all(base);
}

}  // namespace
}  // namespace skillspace
