// `skillspace report DIR` over a batch of runs. The batch scripts (experiments/scripts/) write one
// complete one-seed run directory per process:
//   run_seeds.sh             OUT/seed-<s>/
//   sweep.sh, sweep_slurm.sh OUT/<key=value,...>/seed-<s>/
// aggregateSeeds(OUT) turns OUT into one run directory over all seeds: the runs' CSV files concatenated in
// seed order, config.toml with the union of the seeds, manifest.json naming the runs it aggregates
// (`aggregate_of`) and those it skipped (`skipped`: manifest status not success), then the study's own
// report (summary.md, figures), so its means and CIs are over every seed. The runs must be of one study and
// one config apart from `seeds` (compared key by key; the first differing key is named). A didactic-suite run
// is aggregated per study sub-directory as well. aggregateSweep(OUT) does that for every combination
// directory and writes OUT/sweep.md: one table, a row per combination × claim of the combinations'
// summary.md. Both regenerate everything from the seed-*/ runs, so reporting twice writes the same files.
#pragma once

#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include "experiments/config_io.h"

namespace skillspace::experiments {

// Thrown when no seed-*/ run of a directory finished (a sweep skips such a combination).
struct NothingToAggregate : ConfigError {
  using ConfigError::ConfigError;
};

// DIR holds seed-*/ sub-directories (each a run directory).
bool holdsSeedRuns(const std::filesystem::path& dir);
// DIR holds sub-directories that hold seed-*/ runs (a sweep's combinations).
bool holdsSweep(const std::filesystem::path& dir);

// Returns the files written, relative to `dir`; notes on skipped runs go to `log`. Throws ConfigError for
// runs of different configs or studies, a seed in two runs, CSV files that do not match, or when no run
// finished.
std::vector<std::string> aggregateSeeds(const std::filesystem::path& dir, std::ostream& log);
std::vector<std::string> aggregateSweep(const std::filesystem::path& dir, std::ostream& log);

}  // namespace skillspace::experiments
