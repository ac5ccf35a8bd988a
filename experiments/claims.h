// The paper's claims as data: one row per claim, beside the metric that tests it. A row holds the claim, the
// paper's value, the pass rule (in words and as code) and the metric function, which reads a run
// directory's CSV files. A study's summary.md renders its rows (experiments/didactic.cpp), and the tables
// of measured values in summary.md take the paper column from here, so a claim is stated once.
//
// To add a claim: one row in paperClaims() (experiments/claims.cpp) with its metric; nothing else.
#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "analysis/aggregate.h"
#include "analysis/goal_coverage.h"

namespace skillspace::experiments {

// What a metric measured in one run directory: a value per seed (in seed order) and the statistic the pass
// rule judges, with its text for summary.md.
struct Evidence {
  std::vector<double> per_seed;
  bool available = false;  // false: the CSVs hold nothing to judge (e.g. the variant was not run)
  bool reproduced = false;
  std::string text;        // e.g. "median 3 goals; per seed 4, 2, 4"
};

struct Claim {
  std::string study;    // the study whose run directory the metric reads
  std::string variant;  // the variant the claim is about
  std::string claim;    // what the paper says
  std::string paper;    // the paper's value, as the summary table shows it
  std::string rule;     // the pass rule in words
  double target = 0;    // the number in the rule (goals, ratio bound, fraction of seeds)
  // Reads the run directory `dir` (its config.toml and CSVs) and judges the rule.
  Evidence (*judge)(const std::filesystem::path& dir, const Claim& claim);
};

// Every claim, in the order summary.md lists them.
const std::vector<Claim>& paperClaims();
// The claims of one study (possibly none).
std::vector<const Claim*> claimsOf(const std::string& study);
// The claims of `study` judged on the run directory `dir`, as a markdown section: a table with the claim, the
// paper's value, the pass rule, ours and the verdict ("reproduced" or "not reproduced"); "" when none applies.
std::string claimsTable(const std::filesystem::path& dir, const std::string& study);
// The paper's value of the claim about (study, variant), or `fallback` when there is none.
std::string paperValue(const std::string& study, const std::string& variant, const std::string& fallback);

// --- the metrics (each reads the CSV columns by name; reports/README.md documents them) ---------------

// Orders seed labels (the CSVs' seed column) as numbers, "2" before "10", so that per-seed lists read in seed
// order; a label that is not a whole number sorts after those that are, as text.
struct SeedOrder {
  bool operator()(const std::string& a, const std::string& b) const;
};
// seed label -> V, in seed order
template <class V>
using PerSeed = std::map<std::string, V, SeedOrder>;

// multigoal: per seed, the number of goals that at least `min_fraction` of the final rollouts ended in
// (coverage.csv). Seeds that covered none count 0.
PerSeed<double> goalsCoveredPerSeed(const std::filesystem::path& dir, const std::string& variant,
                                    double min_fraction);
// multigoal: where the final rollouts of each z end (trajectories.csv, the last t of each rollout). Per seed,
// per code (the rollout's z components, each rounded to an integer, joined by ","; meant for the Bernoulli, whose
// z is binary), the number of rollouts ending in goal g (analysis::goalReached of the last position; -1: none).
PerSeed<std::map<std::string, std::map<int, int>>> codeEndGoals(
    const std::filesystem::path& dir, const std::string& variant, const std::vector<analysis::GoalRegion>& goals);
// duplicate-tasks: per seed, the last report's KL(p(z|t1) ‖ p(z|tj)) for j = 1, 2, 3 (kl.csv, 0-based j).
PerSeed<std::map<int, double>> finalKlFromFirstTask(const std::filesystem::path& dir);
// two-goal: per seed, the mean of `column` (abs_error or abs_error_scaled) of inference_error.csv; with `q`
// (fresh | learner), of that q's rows of inference_probe.csv (the fresh-q probe) instead.
PerSeed<double> meanInferenceErrorPerSeed(const std::filesystem::path& dir, const std::string& variant,
                                          const std::string& column, const std::string& q = "");

// duplicate-tasks, over the seeds whose last report has all three: KL(t1‖t3), min(KL(t1‖t2), KL(t1‖t4)), and
// in how many of them the first is the smaller.
struct DuplicateKl {
  std::vector<std::string> seeds;  // the seed labels, in seed order
  std::vector<double> k13, others;
  int smallest = 0;
};
DuplicateKl duplicateKl(const std::filesystem::path& dir);
// duplicate-tasks' KL rule on the seeds `s` (indices into kl's vectors): KL(t1‖t3) is the smaller in each of them,
// and its median is at most ratio_bound × the median of the others.
bool duplicateKlHolds(const DuplicateKl& kl, const std::vector<int>& s, double ratio_bound);
// Per variant, per seed, each task's return at that seed's last evaluation (returns.csv: the rows of the seed's
// largest env_steps; task -> return_mean).
std::map<std::string, PerSeed<std::map<int, double>>> finalReturnsPerTask(const std::filesystem::path& dir);
// Issue 10's returns line for duplicate-tasks: every task's final return, mean over the seeds, is at least this.
inline constexpr double kDuplicateTaskReturnLine = 15;
// Issue 10's three duplicate-tasks lines together on the seeds `s` (indices into kl's vectors): the KL rule
// (duplicateKlHolds) and every task's mean final return over those seeds ≥ return_line. returns[i] is seed
// kl.seeds[i]'s per-task final return, in task order; a seed with fewer tasks than another fails.
bool duplicateLinesHold(const DuplicateKl& kl, const std::vector<std::vector<double>>& returns,
                        const std::vector<int>& s, double ratio_bound, double return_line);
// two-goal: per seed run with both variants, regularized − unregularized mean `column` (`q` as above).
std::vector<double> pairedInferenceErrorDifference(const std::filesystem::path& dir, const std::string& column,
                                                   const std::string& q = "");

// The fraction of the k-element subsets of the seeds {0, ..., n - 1} on which `passes` holds, when k < n and
// there are at most `max_subsets` of them; NaN otherwise. `*count` (if given) gets the number of subsets judged.
// summary.md reports it for the 5-seed subsets of a run with more seeds: how often a 5-seed sample of these
// seeds would pass the rule that the whole run is judged by.
double subsetPassFraction(int n, int k, const std::function<bool(const std::vector<int>& seeds)>& passes,
                          long long* count = nullptr, long long max_subsets = 1000000);

// The median (the mean of the middle two for an even count); NaN when empty.
double median(std::vector<double> x);
// "mean [low, high]" with `precision` decimals.
std::string fmtCi(const analysis::Aggregate& a, int precision = 3);
// The mean of the finite values with its 95 % CI, "mean [low, high]", or the value alone for one of them; "–" for
// none.
std::string fmtMeanCi(const std::vector<double>& values, int precision = 3);

}  // namespace skillspace::experiments
