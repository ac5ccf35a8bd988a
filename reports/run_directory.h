// A run directory: config.toml (the resolved config), manifest.json (what produced the run) and the
// study's CSV files (reports/README.md documents each). An earlier run is never overwritten by accident.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace skillspace::reports {

// Thrown when the user asked for something the run directory cannot do (exit code 2 at the CLI).
struct RunDirectoryError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Creates `dir` (and parents). If it already holds a run (config.toml or manifest.json), refuses with
// RunDirectoryError unless `force`; with `force`, the earlier files stay until each is replaced.
void prepareRunDirectory(const std::filesystem::path& dir, bool force);
bool holdsRun(const std::filesystem::path& dir);

// An exclusive lock on a run directory, held while `skillspace run`, `run --resume` or `report` works in
// it: flock(2) on DIR/.skillspace.lock, a file holding the owner's pid. The kernel drops the lock when the
// process ends, however it ends, so a killed run leaves at most a stale file that the next process takes
// over. A file this process created is removed when the lock is released, and so is one it marked; a
// stale one it neither created nor marked (a refused --resume) is left byte for byte as it was.
class RunLock {
 public:
  static constexpr const char* kFileName = ".skillspace.lock";
  // Takes the lock on the existing directory `dir`; throws RunDirectoryError naming the pid in the file
  // when another process holds it, or naming the file when it cannot be created.
  explicit RunLock(const std::filesystem::path& dir);
  ~RunLock();
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;
  // Writes this process's pid into the lock file (call once the work starts writing).
  void markOwner();

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  bool created_ = false, marked_ = false;
};

struct RunManifest {
  std::string study;
  std::string skillspace_version;
  std::string git_revision;
  std::string command_line;
  std::vector<int> seeds;
  int threads = 1;
  int jobs = 1;  // --jobs, resolved, of the last process that ran it (absent in the file: 1)
  std::string cpu_model;
  std::string numerics;  // agent::numericsDescription() of the process that started the run ("": not written)
  std::string hostname;
  std::string start_time;  // ISO 8601, UTC
  std::string end_time;    // empty while running
  std::string status;      // "running" | "success" | "failed: <message>"
  double wall_seconds = 0;
  std::vector<std::string> outputs;  // files the run wrote, relative to the run directory
  std::vector<std::string> resumed;  // ISO 8601 UTC, one per `skillspace run --resume` (absent when none)
};

std::string toJson(const RunManifest& m);
RunManifest manifestFromJson(const std::string& text, const std::string& source);
void writeManifest(const std::filesystem::path& dir, const RunManifest& m);

std::string nowIso8601();
std::string readCpuModel();
std::string readHostname();

}  // namespace skillspace::reports
