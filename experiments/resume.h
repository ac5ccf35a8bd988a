// Resumable runs (issue 4, "Checkpoints"; DESIGN.md: "runs that can be resumed"). A run of a learning study
// is a fixed list of units, run in order: didactic studies one per variant × seed, pointmass-transfer per
// seed one pre-training per variant and then one per task × method transfer. A unit keeps its CSV rows in
// memory (UnitRows) and its state in RUN_DIR/units/<unit>.ckpt, a checkpoint of agent/checkpoint.h (magic,
// version, CRC-32, atomic write) with the sections
//   study/done           1 once the unit has finished (the file then holds its rows only)
//   study/config         the run's resolved config (a resume under another one is refused)
//   study/rows/<file>    the unit's rows of each CSV file so far, as CSV lines (no header)
//   study/<other>        the study's own state (its evaluation RNG, the last evaluation boundary)
//   everything else      the Trainer (agent/learner_checkpoint.h, with the replay: in deterministic mode the
//                        resumed unit continues bit for bit)
// The CSV files are written once, at the end, as the concatenation in unit order of every unit's rows: a
// straight run and an interrupted and resumed one write the same bytes (deterministic mode, --threads 1).
// Units are independent (own Trainer, environments, RNGs, UnitRows), so `--jobs N` runs up to N of them at
// once (runUnitsInParallel); the unit order of the concatenation is fixed, so the bytes do not depend on N.
// `skillspace run --resume RUN_DIR` skips finished units and continues an unfinished one from its last
// checkpoint; after the run's manifest says success the units/ directory is removed.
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
#include "reports/csv.h"
#include "reports/progress.h"
#include "reports/run_directory.h"

namespace skillspace::experiments {

constexpr int kStoppedExitCode = 3;

// The CSV files of a study, in the order they are written, each with its header.
using CsvSchema = std::vector<std::pair<std::string, std::vector<std::string>>>;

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
// running ones finish, and the first exception is rethrown.
void runUnitsInParallel(int jobs, std::size_t n, const std::function<void(std::size_t)>& work);

// Progress of a run of units that may be resumed and may run several units at once (thread-safe): the
// line shows the sum of the units' work. The work an earlier process did (finished units, a restored
// unit's steps) is skipped, so that the rate and the ETA are this process's. Without skips,
// reports::Progress as is.
class RunProgress {
 public:
  RunProgress(std::string label, std::int64_t total, bool quiet, std::ostream& out)
      : label_(std::move(label)), total_(total), quiet_(quiet), out_(out) {}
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
  // under another resolved config than `config` (config.toml edited by hand), throws ConfigError naming
  // the file (the file is left as it is). `config` is stored in every unit file (study/config).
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
// hold a run (the didactic suite's studies); throws ConfigError naming the first corrupt file. Changes
// nothing on disk.
void checkUnitCheckpoints(const std::filesystem::path& run_dir);

// The manifest with the times of the resumes of the run (the key "resumed", absent when never resumed) and
// the key "jobs" (after "threads"): the --jobs, resolved, of the last process that ran it (absent: 1).
struct ResumableManifest {
  reports::RunManifest manifest;
  std::vector<std::string> resumed;  // ISO 8601 UTC, one per `--resume`
  int jobs = 1;
};
ResumableManifest readResumableManifest(const std::filesystem::path& dir);  // throws ConfigError
void writeResumableManifest(const std::filesystem::path& dir, const ResumableManifest& m);

}  // namespace skillspace::experiments
