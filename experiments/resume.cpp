#include "experiments/resume.h"

#include <Eigen/Core>
#include <atomic>
#include <cstdlib>
#include <exception>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "experiments/config_io.h"
#include "reports/atomic_file.h"

namespace skillspace::experiments {

namespace fs = std::filesystem;

namespace {

// The testing hook: SKILLSPACE_STOP_AFTER_CHECKPOINTS=N (0 or unset: never stop).
void countCheckpointForStopHook() {
  static const long stop_after = [] {
    const char* s = std::getenv("SKILLSPACE_STOP_AFTER_CHECKPOINTS");
    return s ? std::strtol(s, nullptr, 10) : 0L;
  }();
  static std::atomic<long> written{0};  // units on several worker threads write checkpoints
  if (stop_after > 0 && ++written == stop_after) std::_Exit(kStoppedExitCode);
}

const std::string kRowsPrefix = "study/rows/";

}  // namespace

void UnitRows::row(const std::string& file, const std::vector<reports::CsvValue>& values) {
  for (const auto& [name, header] : *schema_)
    if (name == file) {
      if (values.size() != header.size())
        throw std::logic_error("UnitRows: row of " + std::to_string(values.size()) + " values for " +
                               std::to_string(header.size()) + " columns in " + file);
      text_[file] += reports::csvLine(values);
      return;
    }
  throw std::logic_error("UnitRows: " + file + " is not a file of the study");
}

const std::string& UnitRows::text(const std::string& file) const {
  static const std::string empty;
  auto it = text_.find(file);
  return it == text_.end() ? empty : it->second;
}

void UnitRows::save(agent::Checkpoint& ck) const {
  for (const auto& [file, header] : *schema_) ck.putBytes(kRowsPrefix + file, text(file));
}

void UnitRows::load(const agent::Checkpoint& ck) {
  text_.clear();
  for (const auto& [file, header] : *schema_)
    if (ck.has(kRowsPrefix + file)) text_[file] = ck.getBytes(kRowsPrefix + file);
}

void writeUnitCsvs(const fs::path& dir, const CsvSchema& schema, const std::vector<UnitRows>& units,
                   std::vector<std::string>& outputs) {
  for (const auto& [file, header] : schema) {
    std::string text = reports::csvLine(std::vector<reports::CsvValue>(header.begin(), header.end()));
    for (const auto& u : units) text += u.text(file);
    reports::writeFileAtomic(dir / file, text);
    outputs.push_back(file);
  }
}

int resolveJobs(int jobs) {
  if (jobs > 0) return jobs;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

void runUnitsInParallel(int jobs, std::size_t n, const std::function<void(std::size_t)>& work) {
  if (jobs <= 1 || n <= 1) {
    for (std::size_t i = 0; i < n; ++i) work(i);
    return;
  }
  Eigen::initParallel();  // Eigen's cache-size statics, before any worker uses Eigen
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr first;
  std::mutex first_mutex;
  auto worker = [&] {
    for (;;) {
      if (failed) return;
      const std::size_t i = next++;
      if (i >= n) return;
      try {
        work(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(first_mutex);
        if (!first) first = std::current_exception();
        failed = true;
      }
    }
  };
  std::vector<std::thread> threads;
  const std::size_t count = std::min<std::size_t>(static_cast<std::size_t>(jobs), n);
  for (std::size_t t = 0; t < count; ++t) threads.emplace_back(worker);
  for (auto& t : threads) t.join();
  if (first) std::rethrow_exception(first);
}

void RunProgress::skip(std::size_t unit, std::int64_t done) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!progress_) skipped_ += done - unit_done_[unit];
  done_ += done - unit_done_[unit];
  unit_done_[unit] = done;
  if (progress_) progress_->set(done_ - skipped_);
}

void RunProgress::set(std::size_t unit, std::int64_t done) {
  std::lock_guard<std::mutex> lock(mutex_);
  done_ += done - unit_done_[unit];
  unit_done_[unit] = done;
  if (!progress_)
    progress_ = std::make_unique<reports::Progress>(label_ + (skipped_ > 0 ? " (resumed)" : ""), total_ - skipped_,
                                                    quiet_, out_);
  progress_->set(done_ - skipped_);
}

RunUnits::RunUnits(const fs::path& run_dir, bool resume, std::string config)
    : dir_(directory(run_dir)), config_(std::move(config)) {
  if (!resume) {
    remove(run_dir);
    return;
  }
  if (!fs::is_directory(dir_)) return;
  for (const auto& entry : fs::directory_iterator(dir_)) {
    if (entry.path().extension() != ".ckpt") continue;  // a stale "<unit>.ckpt.tmp" of a crash is ignored
    const std::string fix = "; the file is left as it is: delete " + entry.path().string() +
                            " to rerun its unit from the start, or rerun the whole study with --force";
    try {
      auto ck = agent::Checkpoint::read(entry.path().string());
      if (!config_.empty() && ck.has("study/config") && ck.getString("study/config") != config_)
        throw ConfigError("--resume: " + entry.path().string() + " was written under another config than " +
                          (run_dir / "config.toml").string() + " (was it edited?)" + fix);
      saved_.emplace(entry.path().stem().string(), std::move(ck));
    } catch (const agent::CheckpointError& e) {
      throw ConfigError(std::string("--resume: ") + e.what() + fix);
    }
  }
}

const agent::Checkpoint* RunUnits::find(const std::string& unit) const {
  auto it = saved_.find(unit);
  return it == saved_.end() ? nullptr : &it->second;
}

bool RunUnits::isDone(const std::string& unit) const {
  const agent::Checkpoint* ck = find(unit);
  return ck && ck->has("study/done") && ck->getInt("study/done") == 1;
}

void RunUnits::save(const std::string& unit, agent::Checkpoint ck, const UnitRows& rows, bool done) {
  fs::create_directories(dir_);
  rows.save(ck);
  ck.putInt("study/done", done ? 1 : 0);
  ck.putString("study/config", config_);
  ck.write((dir_ / (unit + ".ckpt")).string());
  countCheckpointForStopHook();
}

void RunUnits::remove(const fs::path& run_dir) { fs::remove_all(directory(run_dir)); }

void checkUnitCheckpoints(const fs::path& run_dir) {
  std::vector<fs::path> runs = {run_dir};
  for (const auto& sub : fs::directory_iterator(run_dir))
    if (sub.is_directory() && fs::exists(sub.path() / "config.toml")) runs.push_back(sub.path());
  for (const auto& run : runs) {
    RunUnits check(run, true);
    // The learners a finished unit left for later units (pointmass-transfer's pre-training).
    if (!fs::is_directory(run / "checkpoints")) continue;
    for (const auto& e : fs::directory_iterator(run / "checkpoints"))
      if (e.path().extension() == ".ckpt") try {
          agent::Checkpoint::read(e.path().string());
        } catch (const agent::CheckpointError& err) {
          throw ConfigError(std::string("--resume: ") + err.what() + "; the file is left as it is: delete it and the " +
                            "units/ file of the unit that wrote it to rerun that unit, or rerun the study with --force");
        }
  }
}

ResumableManifest readResumableManifest(const fs::path& dir) {
  const fs::path path = dir / "manifest.json";
  ResumableManifest m;
  try {
    const std::string text = reports::readFile(path);
    m.manifest = reports::manifestFromJson(text, path.string());
    const auto j = nlohmann::json::parse(text);
    m.resumed = j.value("resumed", std::vector<std::string>{});
    m.jobs = j.value("jobs", 1);
  } catch (const std::exception& e) {
    throw ConfigError(std::string(e.what()) + "; " + dir.string() + " holds no readable run manifest");
  }
  return m;
}

void writeResumableManifest(const fs::path& dir, const ResumableManifest& m) {
  const auto base = nlohmann::ordered_json::parse(reports::toJson(m.manifest));
  nlohmann::ordered_json j;
  for (const auto& [key, value] : base.items()) {
    j[key] = value;
    if (key == "threads") j["jobs"] = m.jobs;
  }
  if (!j.contains("jobs")) j["jobs"] = m.jobs;
  if (!m.resumed.empty()) j["resumed"] = m.resumed;
  reports::writeFileAtomic(dir / "manifest.json", j.dump(2) + "\n");
}

}  // namespace skillspace::experiments
