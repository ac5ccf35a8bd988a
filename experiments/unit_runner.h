// The one study runner (experiments/README.md, "Checkpoints and --resume"). A run of a learning study is a
// fixed list of units, run in order: didactic studies one per variant × seed, pointmass-transfer per seed
// one pre-training per variant and then one per task × method transfer. A study supplies its units, its
// per-unit work and its report; UnitRunner does the rest:
//   - the unit list, with what an earlier process left (skip finished units, restore an unfinished one);
//   - up to --jobs units at once, each with its own rows, progress and checkpoint file;
//   - the checkpointed training loop (trainInChunks: train to each boundary, evaluate, checkpoint);
//   - the CSV files, written once at the end from every unit's rows, in unit order.
// runInDirectory is the run lifecycle: the manifest from "running" to "success" or "failed: ...", for
// `skillspace run`, `run --resume` and each study of the didactic suite alike.
//
// A unit keeps its CSV rows in memory (UnitRows) and its state in RUN_DIR/units/<unit>.ckpt, a checkpoint
// of agent/checkpoint.h (magic, version, CRC-32, atomic write) with the sections
//   study/done           1 once the unit has finished (the file then holds its rows only)
//   study/config         the run's resolved config (a resume under another one is refused)
//   study/unit           the unit's name (a file copied over another unit's is refused on resume)
//   study/rows/<file>    the unit's rows of each CSV file so far, as CSV lines (no header)
//   study/target         the last boundary trainInChunks reached (older files: study/eval_target or
//                        study/pretrain_target); study/env_steps the Trainer's steps then
//   study/eval_rng       the unit's evaluation RNG
//   everything else      the Trainer (agent/learner_checkpoint.h, with the replay: in deterministic mode the
//                        resumed unit continues bit for bit)
// A straight run and an interrupted and resumed one write the same bytes (deterministic mode, --threads
// 1), and so do runs with any --jobs: the unit order of the concatenation is fixed.
//
// Testing hook: SKILLSPACE_STOP_AFTER_CHECKPOINTS=N makes the process exit at once with code 3
// (kStoppedExitCode, no clean-up, as if killed) right after it wrote its Nth unit checkpoint (counted over
// all worker threads: with --jobs > 1 which units had written which checkpoints by then varies).
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "agent/checkpoint.h"
#include "agent/learner_config.h"
#include "agent/trainer.h"
#include "dynamics/environment.h"
#include "experiments/study.h"
#include "reports/csv.h"
#include "reports/progress.h"
#include "reports/run_directory.h"

namespace skillspace::experiments {

constexpr int kStoppedExitCode = 3;

// The CSV files of a study, in the order they are written, each with its header.
using CsvSchema = std::vector<std::pair<std::string, std::vector<std::string>>>;

// The 1-based position of `column` in `file` of the schema (gnuplot's `$N`, so that figures address
// columns by name); throws std::logic_error when the schema has no such file or column.
int csvColumn(const CsvSchema& schema, const std::string& file, const std::string& column);

// One unit's rows, per CSV file of the schema.
class UnitRows {
 public:
  explicit UnitRows(const CsvSchema& schema) : schema_(&schema) {}
  // Appends a row to `file` (throws std::logic_error for a file not in the schema or a wrong field count).
  void row(const std::string& file, const std::vector<reports::CsvValue>& values);
  const std::string& text(const std::string& file) const;
  void save(agent::Checkpoint& ck) const;     // study/rows/<file>
  void load(const agent::Checkpoint& ck);     // replaces the rows by the saved ones

 private:
  const CsvSchema* schema_;
  std::map<std::string, std::string> text_;
};

// Writes every file of `schema` into `dir` atomically: the header, then each unit's rows in order; appends
// the file names to `outputs`.
void writeUnitCsvs(const std::filesystem::path& dir, const CsvSchema& schema, const std::vector<UnitRows>& units,
                   std::vector<std::string>& outputs);

// The number of units run at once for `--jobs N`: N, or for 0 the number of hardware threads (at least 1).
int resolveJobs(int jobs);

// Runs work(i) for every i in [0, n), up to `jobs` at once in worker threads, started in index order
// (jobs ≤ 1 or n ≤ 1: one after another on this thread). When one throws, no further unit is started, the
// running ones finish, and the first exception is rethrown. With `slots`, each unit also holds one of them
// while it runs (the suite's studies share the cores that way), asking for it with `priority`.
void runUnitsInParallel(int jobs, std::size_t n, const std::function<void(std::size_t)>& work,
                        JobSlots* slots = nullptr, double priority = 0);

// Progress of a run of units that may be resumed and may run several units at once (thread-safe): the
// line shows the sum of the units' work. The work an earlier process did (finished units, a restored
// unit's steps) is skipped, so that the rate and the ETA are this process's. Without skips,
// reports::Progress as is.
class RunProgress {
 public:
  // tty: as reports::Progress's (-1: redraw on a terminal, 0: whole lines).
  RunProgress(std::string label, std::int64_t total, bool quiet, std::ostream& out, int tty = -1)
      : label_(std::move(label)), total_(total), quiet_(quiet), tty_(tty), out_(out) {}
  // Unit `unit` had done `done` of its work before this process; call before the units start (a later
  // skip counts as work of this process).
  void skip(std::size_t unit, std::int64_t done);
  // Unit `unit` has done `done` of its work (restored steps included); the line shows the work of this
  // process: "<label> (resumed): ... (Σ done − skipped)/(total − skipped)".
  void set(std::size_t unit, std::int64_t done);

 private:
  std::string label_;
  std::int64_t total_, skipped_ = 0, done_ = 0;
  bool quiet_;
  int tty_;
  std::ostream& out_;
  std::map<std::size_t, std::int64_t> unit_done_;
  std::unique_ptr<reports::Progress> progress_;
  std::mutex mutex_;
};

// The units/ directory of one run directory.
class RunUnits {
 public:
  // resume = false: a fresh run; the units/ of an earlier run in `run_dir` (--force) are removed.
  // resume = true: reads and checks every units/*.ckpt at once; a truncated or corrupt one, or one written
  // under another resolved config than `config` (config.toml edited by hand), or naming another unit
  // (study/unit: a file copied over this unit's), throws ConfigError naming the file (the file is left as
  // it is), and so does a units/ that is not a directory. `config` is stored in every unit file
  // (study/config), the unit's name too (study/unit).
  RunUnits(const std::filesystem::path& run_dir, bool resume, std::string config = "");
  // The saved state of a unit, nullptr when there is none (the unit starts from scratch).
  const agent::Checkpoint* find(const std::string& unit) const;
  bool isDone(const std::string& unit) const;
  // Writes the unit's state `ck` (the study's sections, perhaps a Trainer's) with its rows; `done` marks it
  // finished. The file is replaced atomically. Thread-safe for distinct units.
  void save(const std::string& unit, agent::Checkpoint ck, const UnitRows& rows, bool done);
  static std::filesystem::path directory(const std::filesystem::path& run_dir) { return run_dir / "units"; }
  // After the run succeeded: removes units/.
  static void remove(const std::filesystem::path& run_dir);

 private:
  std::filesystem::path dir_;
  std::string config_;
  std::map<std::string, agent::Checkpoint> saved_;
};

// For --resume: reads every units/*.ckpt and checkpoints/*.ckpt of `run_dir` and of its sub-directories that
// hold a run (the didactic suite's studies, with their manifests and configs); throws ConfigError naming the
// first file that is corrupt, not a regular file, the checkpoint of another unit (study/unit), or written
// under another resolved config than `resolved_config` (the sub-directories': their own config.toml's), and
// for a units/ or checkpoints/ that is not a directory. Changes nothing on disk.
void checkUnitCheckpoints(const std::filesystem::path& run_dir, const std::string& resolved_config);

// For --resume, under the run lock: removes the PendingFile temporaries (reports/atomic_file.h) that a killed
// process left in `run_dir`, its units/ and checkpoints/, and those of its sub-directories that hold a run (the
// didactic suite's studies). Returns the paths removed.
std::vector<std::filesystem::path> removeLeftoverTemporariesOfRun(const std::filesystem::path& run_dir);

// --- the runner --------------------------------------------------------------------------------------

// One unit of a run: its name (its checkpoint file is units/<name>.ckpt), its seed and its work in
// environment steps (for the progress line).
struct UnitSpec {
  std::string name;
  int seed = 0;
  std::int64_t work = 0;
};

class UnitRunner;

// What a unit's work sees: its rows, the state an earlier process saved, its progress and checkpoints.
class Unit {
 public:
  std::size_t index() const { return index_; }
  const UnitSpec& spec() const;
  const std::string& name() const { return spec().name; }
  int seed() const { return spec().seed; }
  UnitRows& rows();
  // The state an earlier process saved for this unfinished unit, nullptr when it starts from scratch.
  const agent::Checkpoint* saved() const;
  // The learner config of the unit with the run's --threads applied (N > 1: N actor threads, not
  // bit-identical per seed).
  agent::LearnerConfig learnerConfig(agent::LearnerConfig c) const;
  void progress(std::int64_t done);
  // Writes the unit's state (the study's sections and perhaps a Trainer's) with its rows so far.
  void checkpoint(agent::Checkpoint ck);

 private:
  friend class UnitRunner;
  Unit(UnitRunner& runner, std::size_t index) : runner_(runner), index_(index) {}
  UnitRunner& runner_;
  std::size_t index_;
};

class UnitRunner {
 public:
  // Reads the units/ of ctx.dir on ctx.resume (ConfigError for a corrupt file or another config) and
  // loads the rows of every unit an earlier process saved. `label` heads the progress line.
  UnitRunner(RunContext& ctx, std::string label, CsvSchema schema, std::string resolved_config, std::vector<UnitSpec> units);
  std::size_t size() const { return units_.size(); }
  const UnitSpec& spec(std::size_t u) const { return units_[u]; }
  bool isDone(std::size_t u) const { return store_.isDone(units_[u].name); }
  const agent::Checkpoint* saved(std::size_t u) const { return store_.find(units_[u].name); }
  // Runs work(unit) for every unfinished unit among `which` (indices, in order), up to ctx.jobs at once;
  // when work returns, the unit is marked done with its rows. Empty `which`: every unit.
  void run(const std::function<void(Unit&)>& work, const std::vector<std::size_t>& which = {});
  // Writes every CSV file of the schema (the header, then every unit's rows in unit order) into ctx.dir and
  // names them in ctx.outputs.
  void writeCsvs();

 private:
  friend class Unit;
  RunContext& ctx_;
  std::string progress_label_;
  CsvSchema schema_;
  std::vector<UnitSpec> units_;
  RunUnits store_;
  RunProgress progress_;
  std::vector<UnitRows> rows_;
};

// The checkpointed training loop of a unit: trains `trainer` on `env` to the boundaries min(P, N),
// min(2P, N), ..., N (P = period, N = total environment steps), calls at_boundary(env steps) after each,
// and checkpoints after each but the last (the Trainer with its replay, `eval_rng`, the boundary). A unit
// with saved state is restored first and continues after its last boundary; chunked training learns
// exactly as one train() call (agent/learner_checkpoint.h). `eval_rng` is the unit's evaluation RNG, saved
// and restored with it.
struct TrainingLoop {
  std::int64_t total = 0;
  std::int64_t period = 0;
  agent::MetricsCallback on_metrics;
  std::function<void(std::int64_t env_steps)> at_boundary;
};
void trainInChunks(Unit& unit, agent::Trainer& trainer, const dynamics::Environment& env, Rng& eval_rng,
                   const TrainingLoop& loop);

// --- the run lifecycle ------------------------------------------------------------------------------

// Reads `dir`/manifest.json (ConfigError when it is missing or unreadable).
reports::RunManifest readRunManifest(const std::filesystem::path& dir);

// Runs `study` into `dir` (config.toml written) under the manifest `m`, kept up to date in
// dir/manifest.json: status "running", then "success" (outputs, end time, wall time) or "failed: <what>"
// (and the exception rethrown). After success the units/ checkpoints are removed. `ctx` gives the seeds,
// threads, jobs and resume flag; its dir, outputs and manifest are set here.
void runInDirectory(Study& study, const std::filesystem::path& dir, reports::RunManifest& m, RunContext ctx);

}  // namespace skillspace::experiments
