#include "reports/run_directory.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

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

namespace {
std::string readPid(int fd) {
  char buf[32] = {0};
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  std::string pid = n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "";
  while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
  return pid.find_first_not_of("0123456789") == std::string::npos ? pid : "";
}
void writePid(int fd) {
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) == 0) {
    const ssize_t n = ::pwrite(fd, pid.data(), pid.size(), 0);
    (void)n;
  }
}
}  // namespace

RunLock::RunLock(const std::filesystem::path& dir) : path_(dir / kFileName) {
  for (int attempt = 0; attempt < 100; ++attempt) {
    created_ = false;
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd_ >= 0) created_ = true;
    else if (errno == EEXIST) fd_ = ::open(path_.c_str(), O_RDWR | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
    if (fd_ < 0) {
      if (errno == ENOENT) continue;  // removed between the two opens: try again
      throw RunDirectoryError("cannot open the lock file " + path_.string() + ": " + std::strerror(errno) +
                              "; the directory must be writable");
    }
    struct stat st {};
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd_);
      fd_ = -1;
      throw RunDirectoryError(path_.string() + " is not a regular file; remove it (it is the run directory's lock)");
    }
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const std::string pid = readPid(fd_);
      ::close(fd_);
      fd_ = -1;
      throw RunDirectoryError(dir.string() + " is in use by another skillspace process" +
                              (pid.empty() ? std::string() : " (pid " + pid + ")") + ", which holds its lock " +
                              path_.string() + "; wait until it ends, or stop it" +
                              (pid.empty() ? std::string() : " (kill " + pid + ")") + " and pass --resume");
    }
    // The file may have been removed (by the owner releasing it) between open and flock: then this lock is on
    // an unlinked file, so start again.
    struct stat now {};
    if (::stat(path_.c_str(), &now) == 0 && now.st_ino == st.st_ino && now.st_dev == st.st_dev) {
      if (created_) writePid(fd_);
      return;
    }
    ::close(fd_);
    fd_ = -1;
  }
  throw RunDirectoryError("cannot take the lock " + path_.string() + ": it keeps being replaced");
}

void RunLock::markOwner() {
  if (fd_ < 0 || marked_) return;
  writePid(fd_);
  marked_ = true;
}

RunLock::~RunLock() {
  if (fd_ < 0) return;
  if (created_ || marked_) ::unlink(path_.c_str());  // still locked: a waiting process sees the inode change
  ::close(fd_);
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
  if (!m.numerics.empty()) j["numerics"] = m.numerics;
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
  // Every key is checked for its type (and the integers for their range), so that a hand-edited manifest
  // gets a message naming the key instead of a JSON library error.
  const std::string fix = "; it is written by `skillspace run`: restore it or rerun the study with --force";
  if (!j.is_object()) throw std::runtime_error(source + ": expected a JSON object, got " + std::string(j.type_name()) + fix);
  auto bad = [&](const char* key, const std::string& want) {
    std::string got = j[key].dump();
    if (got.size() > 60) got = got.substr(0, 57) + "...";
    return std::runtime_error(source + ": \"" + key + "\" must be " + want + ", got " + got + fix);
  };
  auto str = [&](const char* key, bool required = false) -> std::string {
    if (!j.contains(key)) {
      if (required) throw std::runtime_error(source + ": the key \"" + key + "\" is missing" + fix);
      return "";
    }
    if (!j[key].is_string()) throw bad(key, "a string");
    return j[key].get<std::string>();
  };
  auto integer = [&](const char* key, int fallback, long long lo, long long hi) -> int {
    if (!j.contains(key)) return fallback;
    const std::string want = "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    if (!j[key].is_number_integer()) throw bad(key, want);
    const long long v = j[key].get<long long>();
    if (v < lo || v > hi) throw bad(key, want);
    return static_cast<int>(v);
  };
  auto strings = [&](const char* key) {
    std::vector<std::string> out;
    if (!j.contains(key)) return out;
    if (!j[key].is_array()) throw bad(key, "an array of strings");
    for (const auto& e : j[key]) {
      if (!e.is_string()) throw bad(key, "an array of strings");
      out.push_back(e.get<std::string>());
    }
    return out;
  };
  RunManifest m;
  m.study = str("study", true);
  m.skillspace_version = str("skillspace_version");
  m.git_revision = str("git_revision");
  m.command_line = str("command_line");
  if (j.contains("seeds")) {
    if (!j["seeds"].is_array()) throw bad("seeds", "an array of integers in [0, 10000000]");
    for (const auto& e : j["seeds"]) {
      if (!e.is_number_integer() || e.get<long long>() < 0 || e.get<long long>() > 10000000)
        throw bad("seeds", "an array of integers in [0, 10000000]");
      m.seeds.push_back(e.get<int>());
    }
  }
  m.threads = integer("threads", 1, 1, 256);  // --threads' range
  m.jobs = integer("jobs", 1, 1, 1024);       // --jobs' range, resolved
  m.cpu_model = str("cpu_model");
  m.numerics = str("numerics");
  m.hostname = str("hostname");
  m.start_time = str("start_time");
  m.end_time = str("end_time");
  m.status = str("status");
  if (j.contains("wall_seconds")) {
    if (!j["wall_seconds"].is_number()) throw bad("wall_seconds", "a number");
    m.wall_seconds = j["wall_seconds"].get<double>();
  }
  m.outputs = strings("outputs");
  m.resumed = strings("resumed");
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
