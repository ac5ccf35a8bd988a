// Child processes without a shell: a program and its arguments go to posix_spawn as an argument vector,
// so no character in them (quotes, ';', '$()', newlines) is ever interpreted. Used by reports/gnuplot.cpp.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace skillspace::reports {

// What execvp would run for `program`: the file itself when the name holds a '/', otherwise the first
// executable regular file named `program` in a directory of $PATH (an empty entry is the current
// directory; without $PATH, /bin:/usr/bin). Empty when there is none.
std::filesystem::path findExecutable(const std::string& program);

struct ProcessResult {
  int exit_code = -1;  // the exit status; -1 when a signal ended the process
  int signal = 0;      // the signal that ended it, else 0
  std::string output;  // everything it wrote to stdout and stderr, interleaved
};

// Runs argv[0] (found by findExecutable) with the arguments argv (argv[0] included, as the program sees
// it) in `working_directory` (empty: the caller's), stdin from /dev/null, stdout and stderr captured.
// Waits for it to end. Throws std::runtime_error naming the program when it cannot be started (not
// found, not executable, or the working directory cannot be entered).
ProcessResult runProcess(const std::vector<std::string>& argv, const std::filesystem::path& working_directory = {});

// A private scratch directory: created by mkdtemp (mode 0700) under std::filesystem::temp_directory_path()
// as <prefix>-XXXXXX, removed with everything in it on destruction.
class TemporaryDirectory {
 public:
  explicit TemporaryDirectory(const std::string& prefix = "skillspace");
  ~TemporaryDirectory();
  TemporaryDirectory(const TemporaryDirectory&) = delete;
  TemporaryDirectory& operator=(const TemporaryDirectory&) = delete;
  const std::filesystem::path& path() const { return path_; }  // absolute

 private:
  std::filesystem::path path_;
};

}  // namespace skillspace::reports
