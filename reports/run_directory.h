// A run directory: config.toml (the resolved config), manifest.json (what produced the run) and the
// study's CSV files (reports/README.md documents each). An earlier run is never overwritten by accident.
#pragma once

#include <filesystem>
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

struct RunManifest {
  std::string study;
  std::string skillspace_version;
  std::string git_revision;
  std::string command_line;
  std::vector<int> seeds;
  int threads = 1;
  int jobs = 1;  // --jobs, resolved, of the last process that ran it (absent in the file: 1)
  std::string cpu_model;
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
