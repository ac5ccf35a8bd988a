#include "reports/run_directory.h"

#include <unistd.h>

#include <chrono>
#include <ctime>
#include <fstream>
#include <nlohmann/json.hpp>

#include "reports/atomic_file.h"

namespace skillspace::reports {

bool holdsRun(const std::filesystem::path& dir) {
  return std::filesystem::exists(dir / "config.toml") || std::filesystem::exists(dir / "manifest.json");
}

void prepareRunDirectory(const std::filesystem::path& dir, bool force) {
  if (std::filesystem::exists(dir) && !std::filesystem::is_directory(dir))
    throw RunDirectoryError("--out " + dir.string() + " exists and is not a directory");
  if (holdsRun(dir) && !force)
    throw RunDirectoryError("--out " + dir.string() +
                            " already holds a run (config.toml/manifest.json); choose another --out, "
                            "or pass --force to overwrite it");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw RunDirectoryError("cannot create --out " + dir.string() + ": " + ec.message());
}

std::string toJson(const RunManifest& m) {
  nlohmann::ordered_json j;
  j["study"] = m.study;
  j["skillspace_version"] = m.skillspace_version;
  j["git_revision"] = m.git_revision;
  j["command_line"] = m.command_line;
  j["seeds"] = m.seeds;
  j["threads"] = m.threads;
  j["jobs"] = m.jobs;
  j["cpu_model"] = m.cpu_model;
  j["hostname"] = m.hostname;
  j["start_time"] = m.start_time;
  j["end_time"] = m.end_time;
  j["status"] = m.status;
  j["wall_seconds"] = m.wall_seconds;
  j["outputs"] = m.outputs;
  if (!m.resumed.empty()) j["resumed"] = m.resumed;
  return j.dump(2) + "\n";
}

RunManifest manifestFromJson(const std::string& text, const std::string& source) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw std::runtime_error(source + ": not valid JSON (" + e.what() + ")");
  }
  RunManifest m;
  try {
    m.study = j.at("study").get<std::string>();
    m.skillspace_version = j.value("skillspace_version", "");
    m.git_revision = j.value("git_revision", "");
    m.command_line = j.value("command_line", "");
    m.seeds = j.value("seeds", std::vector<int>{});
    m.threads = j.value("threads", 1);
    m.jobs = j.value("jobs", 1);
    m.cpu_model = j.value("cpu_model", "");
    m.hostname = j.value("hostname", "");
    m.start_time = j.value("start_time", "");
    m.end_time = j.value("end_time", "");
    m.status = j.value("status", "");
    m.wall_seconds = j.value("wall_seconds", 0.0);
    m.outputs = j.value("outputs", std::vector<std::string>{});
    m.resumed = j.value("resumed", std::vector<std::string>{});
  } catch (const std::exception& e) {
    throw std::runtime_error(source + ": unexpected manifest content (" + e.what() + ")");
  }
  return m;
}

void writeManifest(const std::filesystem::path& dir, const RunManifest& m) {
  writeFileAtomic(dir / "manifest.json", toJson(m));
}

std::string nowIso8601() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string readCpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      auto p = line.find(':');
      if (p != std::string::npos) return line.substr(line.find_first_not_of(' ', p + 1));
    }
  return "unknown";
}

std::string readHostname() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

}  // namespace skillspace::reports
