// Atomic file output: write to a temporary name in the same directory, flush, then rename, so that
// a reader (or a crash) never sees a half-written file and an earlier version stays valid until then.
#pragma once

#include <filesystem>
#include <cstdint>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace skillspace::reports {

// Writes `content` to `path` atomically. Throws std::runtime_error naming the path on failure.
void writeFileAtomic(const std::filesystem::path& path, const std::string& content);

// The largest file readFile reads by default (configs, manifests, CSV files, summaries): 1 GiB.
constexpr std::uintmax_t kMaxReadBytes = std::uintmax_t(1) << 30;

// Thrown by readFile for a path that is not a regular file (a directory, a FIFO, a device such as
// /dev/zero, also through a symlink) or one larger than the cap: bad user input, not a failure.
struct UnreadableFileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Reads a whole regular file of at most `max_bytes` bytes; throws UnreadableFileError naming the path for
// anything else (it never blocks on a FIFO nor reads a device without end), std::runtime_error naming the
// path if it cannot be read.
std::string readFile(const std::filesystem::path& path, std::uintmax_t max_bytes = kMaxReadBytes);

// A new, empty file with a unique hidden name beside `target` (".skillspace-XXXXXXXX.tmp" in target's
// directory, X a letter or digit), for output that another writer fills (gnuplot: reports/gnuplot.h) or
// that AtomicOfstream streams into;
// commit() renames it onto `target`, replacing what was there in one step. Destroyed without commit, it
// is removed and `target` is untouched. Its mode is that of a new file (0666 less the umask). Throws
// std::runtime_error naming the directory when the file cannot be created.
class PendingFile {
 public:
  explicit PendingFile(std::filesystem::path target);
  ~PendingFile();
  PendingFile(const PendingFile&) = delete;
  PendingFile& operator=(const PendingFile&) = delete;
  const std::filesystem::path& path() const { return tmp_; }  // the temporary
  const std::filesystem::path& target() const { return target_; }
  void commit();

 private:
  std::filesystem::path target_, tmp_;
  bool committed_ = false;
};

// Removes the temporaries that PendingFiles left directly in `dir` when their process died before commit or
// destruction (SIGKILL, power loss): regular files named exactly like PendingFile's (".skillspace-", 8 letters
// or digits, ".tmp"). Nothing else is touched, nor anything in subdirectories. Call it only while no other
// process can be writing into `dir` (the run lock of reports/run_directory.h). Returns the paths removed; a
// missing `dir` removes nothing.
std::vector<std::filesystem::path> removeLeftoverTemporaries(const std::filesystem::path& dir);

// A stream to a unique temporary beside `path` (a PendingFile: two writers of one path never share it, and
// no file of the user's such as `path + ".tmp"` is touched) that becomes `path` on commit(); destroyed
// without commit, the temporary is removed and `path` is untouched.
class AtomicOfstream {
 public:
  explicit AtomicOfstream(std::filesystem::path path, std::ios::openmode mode = std::ios::out);
  ~AtomicOfstream();
  AtomicOfstream(const AtomicOfstream&) = delete;
  AtomicOfstream& operator=(const AtomicOfstream&) = delete;
  std::ofstream& stream() { return out_; }
  const std::filesystem::path& path() const { return path_; }
  void commit();

 private:
  std::filesystem::path path_;
  PendingFile pending_;  // declared before out_: the stream closes before the file is removed
  std::ofstream out_;
};

}  // namespace skillspace::reports
