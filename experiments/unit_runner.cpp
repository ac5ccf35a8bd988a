#include "experiments/unit_runner.h"

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <exception>
#include <memory>
#include <stdexcept>
#include <thread>

#include "experiments/config_io.h"
#include "reports/run_directory.h"
#include "experiments/study.h"
#include "agent/learner_checkpoint.h"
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

int csvColumn(const CsvSchema& schema, const std::string& file, const std::string& column) {
  for (const auto& [name, header] : schema)
    if (name == file) {
      const auto it = std::find(header.begin(), header.end(), column);
      if (it == header.end()) throw std::logic_error("csvColumn: " + file + " has no column " + column);
      return static_cast<int>(it - header.begin()) + 1;
    }
  throw std::logic_error("csvColumn: " + file + " is not a file of the schema");
}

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

void runUnitsInParallel(int jobs, std::size_t n, const std::function<void(std::size_t)>& work, JobSlots* slots,
                        double priority) {
  struct Held {  // a slot held while one unit runs
    JobSlots* slots;
    Held(JobSlots* s, double priority) : slots(s) {
      if (slots) slots->acquire(priority);
    }
    ~Held() {
      if (slots) slots->release();
    }
  };
  if (jobs <= 1 || n <= 1) {
    for (std::size_t i = 0; i < n; ++i) {
      Held held(slots, priority);
      work(i);
    }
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
      if (i >= n) return;  // without waiting for a slot: a study with no units left finishes at once
      Held held(slots, priority);
      if (failed) return;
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
                                                    quiet_, out_, tty_);
  progress_->set(done_ - skipped_);
}

RunUnits::RunUnits(const fs::path& run_dir, bool resume, std::string config)
    : dir_(directory(run_dir)), config_(std::move(config)) {
  if (!resume) {
    remove(run_dir);
    return;
  }
  std::error_code ec;
  const auto status = fs::symlink_status(dir_, ec);
  if (!fs::exists(status)) return;
  if (!fs::is_directory(status))
    throw ConfigError("--resume: " + dir_.string() + " is not a directory (it holds the units' checkpoints); remove it " +
                      "to rerun every unit from the start, or rerun the whole study with --force");
  for (const auto& entry : fs::directory_iterator(dir_)) {
    if (entry.path().extension() != ".ckpt") continue;  // a crash's stale temporary (".skillspace-XXXXXXXX.tmp") is ignored
    const std::string fix = "; the file is left as it is: delete " + entry.path().string() +
                            " to rerun its unit from the start, or rerun the whole study with --force";
    try {
      auto ck = agent::Checkpoint::read(entry.path().string());
      const std::string unit = entry.path().stem().string();
      if (ck.has("study/unit") && ck.getString("study/unit") != unit)
        throw ConfigError("--resume: " + entry.path().string() + " holds the checkpoint of unit " +
                          ck.getString("study/unit") + ", not of " + unit + " (was it copied or renamed?)" + fix);
      if (!config_.empty() && ck.has("study/config") && ck.getString("study/config") != config_)
        throw ConfigError("--resume: " + entry.path().string() + " was written under another config than " +
                          (run_dir / "config.toml").string() + " (was it edited?)" + fix);
      saved_.emplace(unit, std::move(ck));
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
  ck.putString("study/unit", unit);  // a file copied over another unit's is refused on --resume
  ck.write((dir_ / (unit + ".ckpt")).string());
  countCheckpointForStopHook();
}

void RunUnits::remove(const fs::path& run_dir) { fs::remove_all(directory(run_dir)); }

void checkUnitCheckpoints(const fs::path& run_dir, const std::string& resolved_config) {
  std::vector<std::pair<fs::path, std::string>> runs = {{run_dir, resolved_config}};
  for (const auto& sub : fs::directory_iterator(run_dir))
    if (sub.is_directory() && fs::exists(sub.path() / "config.toml") && fs::exists(sub.path() / "manifest.json")) {
      // A study of the didactic suite: it resumes with its own config.toml and manifest, checked here.
      const fs::path config = sub.path() / "config.toml";
      readRunManifest(sub.path());
      std::string text;
      try {
        text = reports::readFile(config);
      } catch (const std::runtime_error& e) {
        throw ConfigError(std::string("--resume: ") + e.what());
      }
      const toml::table table = parseToml(text, config.string());
      const toml::node* name = table.get("study");
      if (!name || !name->is_string())
        throw ConfigError("--resume: " + config.string() + ": the key `study` must be a string naming the study");
      auto study = makeStudy(name->as_string()->get());
      study->configure(table);
      runs.emplace_back(sub.path(), study->resolvedConfig());
    }
  for (const auto& [run, config] : runs) {
    RunUnits check(run, true, config);
    // The learners a finished unit left for later units (pointmass-transfer's pre-training).
    std::error_code ec;
    const auto status = fs::symlink_status(run / "checkpoints", ec);
    if (!fs::exists(status)) continue;
    if (!fs::is_directory(status))
      throw ConfigError("--resume: " + (run / "checkpoints").string() + " is not a directory; remove it and units/ " +
                        "to rerun the study's units, or rerun the study with --force");
    for (const auto& e : fs::directory_iterator(run / "checkpoints"))
      if (e.path().extension() == ".ckpt") try {
          agent::Checkpoint::read(e.path().string());
        } catch (const agent::CheckpointError& err) {
          throw ConfigError(std::string("--resume: ") + err.what() + "; the file is left as it is: delete it and the " +
                            "units/ file of the unit that wrote it to rerun that unit, or rerun the study with --force");
        }
  }
}

std::vector<fs::path> removeLeftoverTemporariesOfRun(const fs::path& run_dir) {
  std::vector<fs::path> runs = {run_dir};
  for (const auto& sub : fs::directory_iterator(run_dir))
    if (sub.is_directory() && fs::exists(sub.path() / "config.toml") && fs::exists(sub.path() / "manifest.json"))
      runs.push_back(sub.path());
  std::vector<fs::path> removed;
  for (const fs::path& run : runs) {
    // A study's directory may be resumed on its own by another process: its lock, or it is left alone.
    std::unique_ptr<reports::RunLock> lock;
    if (run != run_dir) try {
        lock = std::make_unique<reports::RunLock>(run);
      } catch (const reports::RunDirectoryError&) {
        continue;
      }
    for (const fs::path& dir : {run, RunUnits::directory(run), run / "checkpoints"}) {
      std::error_code ec;  // a symlinked directory may be shared with another run: left alone
      if (!fs::is_directory(fs::symlink_status(dir, ec))) continue;
      for (fs::path& p : reports::removeLeftoverTemporaries(dir)) removed.push_back(std::move(p));
    }
  }
  return removed;
}

// --- the runner --------------------------------------------------------------------------------------

const UnitSpec& Unit::spec() const { return runner_.units_[index_]; }
UnitRows& Unit::rows() { return runner_.rows_[index_]; }
const agent::Checkpoint* Unit::saved() const { return runner_.saved(index_); }
void Unit::progress(std::int64_t done) { runner_.progress_.set(index_, done); }
void Unit::checkpoint(agent::Checkpoint ck) { runner_.store_.save(name(), std::move(ck), rows(), false); }

agent::LearnerConfig Unit::learnerConfig(agent::LearnerConfig c) const {
  if (runner_.ctx_.threads > 1) {
    c.trainer.deterministic = false;
    c.actor.threads = runner_.ctx_.threads;
  }
  return c;
}

namespace {
// The environment steps an unfinished unit's Trainer had when it was saved (older files: its boundary).
std::int64_t savedSteps(const agent::Checkpoint& ck) {
  for (const char* key : {"study/env_steps", "study/target", "study/eval_target", "study/pretrain_target"})
    if (ck.has(key)) return ck.getInt(key);
  return 0;
}
std::int64_t savedTarget(const agent::Checkpoint& ck) {
  for (const char* key : {"study/target", "study/eval_target", "study/pretrain_target"})
    if (ck.has(key)) return ck.getInt(key);
  throw ConfigError("--resume: a unit checkpoint holds a Trainer but no boundary (study/target); delete it to rerun its unit");
}
}  // namespace

UnitRunner::UnitRunner(RunContext& ctx, std::string label, CsvSchema schema, std::string resolved_config,
                       std::vector<UnitSpec> units)
    : ctx_(ctx),
      progress_label_(label),
      schema_(std::move(schema)),
      units_(std::move(units)),
      store_(ctx.dir, ctx.resume, std::move(resolved_config)),
      progress_(std::move(label),
                [&] {
                  std::int64_t total = 0;
                  for (const auto& u : units_) total += u.work;
                  return total;
                }(),
                ctx.quiet, *ctx.log, ctx.progress_tty),
      rows_(units_.size(), UnitRows(schema_)) {
  for (std::size_t u = 0; u < units_.size(); ++u) {
    const agent::Checkpoint* ck = saved(u);
    if (!ck) continue;
    rows_[u].load(*ck);
    progress_.skip(u, isDone(u) ? units_[u].work : savedSteps(*ck));
  }
  if (!ctx.quiet && ctx.log) {  // the start line: the study, its units and the output directory
    std::size_t done = 0;
    std::string names;
    for (std::size_t u = 0; u < units_.size(); ++u) {
      done += isDone(u) ? 1 : 0;
      if (u < 6) names += (u ? ", " : "") + units_[u].name;
    }
    if (units_.size() > 6) names += ", ...";
    *ctx.log << progress_label_ << ": " << units_.size() << (units_.size() == 1 ? " unit" : " units") << " (" << names
             << ")" << (done ? ", " + std::to_string(done) + " already done" : "") << ", up to " << ctx.jobs
             << " at once, into " << ctx.dir.string() << "\n";
  }
}

void UnitRunner::run(const std::function<void(Unit&)>& work, const std::vector<std::size_t>& which) {
  std::vector<std::size_t> todo;
  for (std::size_t u = 0; u < units_.size(); ++u)
    if (!isDone(u) && (which.empty() || std::find(which.begin(), which.end(), u) != which.end())) todo.push_back(u);
  runUnitsInParallel(
      ctx_.jobs, todo.size(),
      [&](std::size_t k) {
        Unit unit(*this, todo[k]);
        work(unit);
        store_.save(unit.name(), agent::Checkpoint{}, unit.rows(), true);
        progress_.set(unit.index(), units_[unit.index()].work);
      },
      ctx_.slots.get(), ctx_.slot_priority);
}

void UnitRunner::writeCsvs() { writeUnitCsvs(ctx_.dir, schema_, rows_, ctx_.outputs); }

void trainInChunks(Unit& unit, agent::Trainer& trainer, const dynamics::Environment& env, Rng& eval_rng,
                   const TrainingLoop& loop) {
  std::int64_t target = std::min(loop.period, loop.total);
  if (const agent::Checkpoint* saved = unit.saved()) {
    agent::restoreTrainer(trainer, *saved);
    if (saved->has("study/eval_rng")) saved->getRng("study/eval_rng", eval_rng);
    target = std::min(savedTarget(*saved) + loop.period, loop.total);
  }
  for (;; target = std::min(target + loop.period, loop.total)) {
    trainer.train(env, target, loop.on_metrics, [&](std::int64_t steps, std::int64_t) { unit.progress(steps); });
    if (loop.at_boundary) loop.at_boundary(trainer.envSteps());
    if (target >= loop.total) break;
    agent::Checkpoint ck = agent::makeTrainerCheckpoint(trainer, /*with_replay=*/true);
    ck.putRng("study/eval_rng", eval_rng);
    ck.putInt("study/target", target);
    ck.putInt("study/env_steps", trainer.envSteps());
    unit.checkpoint(std::move(ck));
  }
}

// --- the run lifecycle ------------------------------------------------------------------------------

reports::RunManifest readRunManifest(const fs::path& dir) {
  const fs::path path = dir / "manifest.json";
  try {
    return reports::manifestFromJson(reports::readFile(path), path.string());
  } catch (const std::exception& e) {
    throw ConfigError(std::string(e.what()) + "; " + dir.string() + " holds no readable run manifest");
  }
}

void runInDirectory(Study& study, const fs::path& dir, reports::RunManifest& m, RunContext ctx) {
  m.status = "running";
  m.end_time.clear();
  reports::writeManifest(dir, m);
  ctx.dir = dir;
  ctx.manifest = &m;
  ctx.outputs = {"config.toml", "manifest.json"};
  const auto t0 = std::chrono::steady_clock::now();
  auto finish = [&](const std::string& status) {
    m.end_time = reports::nowIso8601();
    m.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    m.status = status;
    m.outputs = ctx.outputs;
    reports::writeManifest(dir, m);
  };
  try {
    study.run(ctx);
  } catch (const std::exception& e) {
    finish(std::string("failed: ") + e.what());
    throw;
  }
  finish("success");
  RunUnits::remove(dir);
}

}  // namespace skillspace::experiments
