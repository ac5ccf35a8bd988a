// A study: a named experiment with a TOML config (experiments/configs/<name>.toml holds its
// defaults), a runner that writes CSV into a run directory, and a report that regenerates
// summary.md (and figures) from those CSVs alone.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "experiments/config_io.h"
#include "reports/run_directory.h"

namespace skillspace::experiments {

// A counting semaphore over the units that may run at once when several studies share the cores (the
// didactic suite runs its studies side by side): a unit runs only while it holds a slot. A free slot goes to
// the waiting unit of the highest priority, and among equal priorities to the one that asked first: the suite
// gives the longest units (Study::unitCost) the first slots, so that the run does not end on one long unit
// with the other cores idle.
class JobSlots {
 public:
  explicit JobSlots(int slots) : free_(slots) {}
  void acquire(double priority = 0) {
    std::unique_lock<std::mutex> lock(mutex_);
    const Waiter me{priority, next_ticket_++};
    waiting_.insert(me);
    freed_.wait(lock, [&] { return free_ > 0 && waiting_.begin()->ticket == me.ticket; });
    waiting_.erase(waiting_.begin());
    --free_;
    if (free_ > 0 && !waiting_.empty()) freed_.notify_all();  // the next waiter may take another free slot
  }
  void release() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++free_;
    }
    freed_.notify_all();  // every waiter checks whether it is first
  }
  // The units waiting for a slot now.
  std::size_t waiting() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return waiting_.size();
  }

 private:
  struct Waiter {
    double priority;
    std::uint64_t ticket;
    bool operator<(const Waiter& o) const { return priority != o.priority ? priority > o.priority : ticket < o.ticket; }
  };
  mutable std::mutex mutex_;
  std::condition_variable freed_;
  int free_;
  std::uint64_t next_ticket_ = 0;
  std::set<Waiter> waiting_;  // first: the one the next free slot goes to
};

struct RunContext {
  std::filesystem::path dir;  // the run directory (exists, empty of earlier runs or --force)
  std::vector<int> seeds;
  int threads = 1;
  // --jobs N (resolved, ≥ 1): units run at once (experiments/unit_runner.h, UnitRunner); with
  // threads > 1 each unit has its own `threads` actor threads, so the run uses up to jobs × threads.
  int jobs = 1;
  bool quiet = false;
  // Shared by studies that run side by side (the suite): at most `jobs` units of all of them at once.
  // Null: each study runs up to `jobs` units of its own.
  std::shared_ptr<JobSlots> slots;
  // The priority this run's units ask for a slot with (JobSlots): the suite sets each study's unitCost.
  double slot_priority = 0;
  // The progress line: -1 redraws it on a terminal; 0 prints whole lines (the suite's concurrent studies).
  int progress_tty = -1;
  // --resume: continue the run from its units/ checkpoints (experiments/unit_runner.h); false: a fresh run.
  bool resume = false;
  std::ostream* log = nullptr;         // where progress and notes go (stderr at the CLI); units write to it
                                       // only through RunProgress (thread-safe)
  std::vector<std::string> outputs;    // files written, relative to dir (for the manifest)
  // The run's manifest (experiments/unit_runner.h, runInDirectory): the provenance a sub-run copies.
  const reports::RunManifest* manifest = nullptr;
};

class Study {
 public:
  virtual ~Study() = default;
  virtual std::string name() const = 0;
  virtual std::string description() const = 0;
  // Reads the study's config from a parsed table; throws ConfigError on bad input.
  virtual void configure(const toml::table& table) = 0;
  // The fully resolved config (every key, defaults included) for config.toml.
  virtual std::string resolvedConfig() = 0;
  virtual std::vector<int> seeds() const = 0;
  virtual void setSeeds(const std::vector<int>& seeds) = 0;
  virtual void run(RunContext& context) = 0;
  // An estimate of the memory the run holds at once with up to `jobs` units running (its learners with
  // their replays and batches, agent/learner_budget.h), checked against --max-memory before anything is
  // written; 0 when it is small or not known.
  virtual std::int64_t estimateMemoryBytes(int jobs) const {
    (void)jobs;
    return 0;
  }
  // A relative estimate of one unit's compute (learner updates × network columns, agent/learner_budget.h),
  // by which the suite gives its studies' longest units the free slots first (JobSlots); 0 when not known.
  virtual double unitCost() const { return 0; }
  // Regenerates summary.md (and figures) from the CSVs in `dir`; returns the files written.
  virtual std::vector<std::string> report(const std::filesystem::path& dir, std::ostream& log) = 0;
};

// A study whose config is the struct Config (with the visit/validate convention of config_io.h;
// Config has members `std::string study` and `std::vector<int> seeds`).
template <class Config>
class ConfiguredStudy : public Study {
 public:
  void configure(const toml::table& table) override {
    Config c;
    readConfig(table, c);
    config_ = c;
  }
  std::string resolvedConfig() override { return writeConfig(config_); }
  std::vector<int> seeds() const override { return config_.seeds; }
  void setSeeds(const std::vector<int>& seeds) override { config_.seeds = seeds; }
  const Config& config() const { return config_; }

 protected:
  Config config_;
};

struct StudyInfo {
  std::string name;
  std::string description;
  std::function<std::unique_ptr<Study>()> make;
};

// Every study `skillspace list` shows, in order.
const std::vector<StudyInfo>& studyRegistry();
// Finds a study by name; throws ConfigError listing the known names.
std::unique_ptr<Study> makeStudy(const std::string& name);
// The default config text of a study (experiments/configs/<name>.toml, embedded at build time).
std::string defaultConfigText(const std::string& name);

}  // namespace skillspace::experiments
