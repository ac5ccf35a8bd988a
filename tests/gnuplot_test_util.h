// Helpers shared by tests/process_test.cpp, tests/render_test.cpp and tests/no_shell_integration_test.cpp
// (listDir also by tests/csv_test.cpp and tests/checkpoint_test.cpp):
// a directory name that a shell would interpret (quotes, ';', '$()', a newline, spaces), a check that
// nothing it would have run (`touch INJECTED...`) ran, files a user keeps beside a picture, and a fixture
// that skips where gnuplot is missing.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "reports/atomic_file.h"
#include "reports/gnuplot.h"

namespace skillspace::test {

namespace fs = std::filesystem;

// Run through a shell, with or without single quotes around it, this name touches INJECTED or INJECTED2.
inline const std::string kHostileName = "it's a run; $(touch INJECTED) '; touch INJECTED2; '\nline two";

// A fresh empty directory for one test: <tmp>/skillspace_<name>_<pid>.
inline fs::path freshDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("skillspace_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// base/kHostileName, created.
inline fs::path makeHostileDir(const fs::path& base) {
  fs::create_directories(base / kHostileName);
  return base / kHostileName;
}

// The files named INJECTED* below `root` (recursively) and in the current directory.
inline std::vector<fs::path> injectedFiles(const fs::path& root) {
  std::vector<fs::path> found;
  const auto check = [&](const fs::directory_entry& e) {
    if (e.path().filename().string().rfind("INJECTED", 0) == 0) found.push_back(e.path());
  };
  for (const auto& e : fs::recursive_directory_iterator(root)) check(e);
  for (const auto& e : fs::directory_iterator(fs::current_path())) check(e);
  return found;
}

// The names in `dir` (not recursive), sorted.
inline std::vector<std::string> listDir(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

inline bool isPng(const fs::path& p) {
  return fs::is_regular_file(p) && reports::readFile(p).substr(0, 4) == "\x89PNG";
}

// A user's own dir/scene.gp and dir/scene.err, which the old renderer overwrote and deleted when it drew
// dir/scene.png; expectUserFilesKept checks they are as written and that only scene.png was added.
inline void writeUserFiles(const fs::path& dir) {
  reports::writeFileAtomic(dir / "scene.gp", "my own script\n");
  reports::writeFileAtomic(dir / "scene.err", "my own notes\n");
}
inline void expectUserFilesKept(const fs::path& dir) {
  EXPECT_TRUE(isPng(dir / "scene.png"));
  EXPECT_EQ(reports::readFile(dir / "scene.gp"), "my own script\n");
  EXPECT_EQ(reports::readFile(dir / "scene.err"), "my own notes\n");
  EXPECT_EQ(listDir(dir), (std::vector<std::string>{"scene.err", "scene.gp", "scene.png"}));
}

// A fake gnuplot in dir/gnuplot that prints "fake gnuplot: cannot draw" to stderr and exits 1.
inline fs::path writeFailingGnuplot(const fs::path& dir) {
  reports::writeFileAtomic(dir / "gnuplot", "#!/bin/sh\necho 'fake gnuplot: cannot draw' >&2\nexit 1\n");
  fs::permissions(dir / "gnuplot", fs::perms::owner_all);
  return dir / "gnuplot";
}

class WithGnuplot : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!reports::gnuplotAvailable()) GTEST_SKIP() << "gnuplot not on PATH";
  }
};

}  // namespace skillspace::test
