// Derivative-free embedding search (beyond the paper; docs/DESIGN.md "Beyond the paper").
// Transfer without learning: with the skill policy π_θ(a|s,z) frozen, find the constant z — or a sequence
// z_1..z_S, each held K steps — that maximizes the mean episode return on the new task:
//   z* = argmax_{z ∈ box} (1/E) Σ_e R(z, seed_e),   box = μ ± 3σ of the pre-training marginal p(z)
// Every candidate is evaluated on the SAME E episode seeds (common random numbers: differences between
// candidates are not drowned by episode noise, and the objective is a deterministic function of z), the
// number of candidates is fixed by the episode budget, and the winner is re-evaluated on fresh seeds so its
// reported return is not biased upwards by the search's selection.
//
// The search knows nothing of environments or networks: the caller passes `evaluate`, which runs one
// episode per seed with the given z (or sequence: z_k = x.segment(k·d, d), held config.hold_steps steps,
// the last one to the episode's end) and returns the mean return.
//
// Randomness: the episode seeds and NLopt's seed are drawn from the passed Rng. NLopt's own generator is
// global to the NLopt library (nlopt::srand): searchEmbedding() reseeds it before each run, so a search is
// reproducible for a given Rng state, but two searches running concurrently in one process share (and race
// on) it — run NLopt searches one at a time (the episodes inside `evaluate` may run in parallel).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace skillspace::agent {

// nlopt_search.* keys.
struct EmbeddingSearchConfig {
  // crs2: NLOPT_GN_CRS2_LM (controlled random search with local mutation, global);
  // bobyqa: NLOPT_LN_BOBYQA from the box centre (local, quadratic models);
  // direct: NLOPT_GN_DIRECT_L (deterministic global); sbplx: NLOPT_LN_SBPLX (local, from the centre);
  // crs2-bobyqa: crs2 for the first (1 − local_fraction) of the evaluations, then bobyqa from its best
  // (trust region 5% of the box) with what is left; direct-bobyqa: the same with direct as the global phase.
  // Default crs2-bobyqa: the only choice that is best or close to best on every test function (plateaus of
  // a sparse return, two bumps, 6-D sequences); numbers in agent/README.md, "Checkpoints and embedding search".
  std::string algorithm = "crs2-bobyqa";
  int budget_episodes = 2000;       // episodes for the whole search (the fresh re-evaluation not included)
  int episodes_per_candidate = 10;  // E: the common seeds; max evaluations = budget / E
  int fresh_episodes = 100;         // episodes of the winner's re-evaluation on fresh seeds
  int sequence_length = 1;          // S: 1 = a constant z; S > 1 searches S·d numbers
  int hold_steps = 50;              // K: steps each z of a sequence is held (applied by the caller's evaluate)
  double box_sigmas = 3.0;          // the box is μ ± box_sigmas·σ of the pre-training marginal
  int population = 0;               // crs2 population; 0 = NLopt's default 10·(n + 1)
  double local_fraction = 0.3;      // crs2-bobyqa: share of the evaluations for the local phase
  double xtol = 1e-4;               // stop when steps are below xtol × box width (local methods, crs2)

  template <class V>
  void visit(V& v) {
    v.field("algorithm", algorithm, {"crs2", "bobyqa", "direct", "sbplx", "crs2-bobyqa", "direct-bobyqa"});
    v.field("budget_episodes", budget_episodes, 1, 100000000);
    v.field("episodes_per_candidate", episodes_per_candidate, 1, 1000000);
    v.field("fresh_episodes", fresh_episodes, 1, 1000000);
    v.field("sequence_length", sequence_length, 1, 64);
    v.field("hold_steps", hold_steps, 1, 1000000);
    v.field("box_sigmas", box_sigmas, 1e-3, 100.0);
    v.field("population", population, 0, 100000);
    v.field("local_fraction", local_fraction, 0.0, 1.0);
    v.field("xtol", xtol, 0.0, 1.0);
  }
  // Ranges as in visit, plus: the budget must allow at least 2 candidates
  // ("config: nlopt_search.budget_episodes (5) must allow at least 2 candidates of
  //  nlopt_search.episodes_per_candidate (10) episodes"). Throws std::invalid_argument naming the key.
  void validate() const;
  int maxEvaluations() const { return budget_episodes / episodes_per_candidate; }
};

using EpisodeSeeds = std::vector<std::uint64_t>;
// Mean return of the episodes with these seeds, acting with x (size S·d). Exceptions propagate out of
// searchEmbedding unchanged. A non-finite return counts as the worst possible candidate.
using EvaluateReturn = std::function<double(const Eigen::VectorXd& x, const EpisodeSeeds& seeds)>;

struct EmbeddingSearchCandidate {
  Eigen::VectorXd x;   // S·d
  double mean_return;  // on the search seeds
};

struct EmbeddingSearchResult {
  Eigen::VectorXd best;   // S·d; z_k = best.segment(k·d, d)
  double search_return;   // best's mean return on the search seeds (the maximum found)
  double fresh_return;    // best's mean return on fresh_seeds (the number to report)
  int evaluations = 0;    // candidates evaluated by the search (≤ config.maxEvaluations())
  int episodes = 0;       // evaluations × episodes_per_candidate (≤ budget_episodes)
  EpisodeSeeds search_seeds;  // shared by every candidate
  EpisodeSeeds fresh_seeds;   // disjoint from search_seeds
  std::string stop_reason;    // NLopt's, e.g. "maxeval reached", "xtol reached"
  std::vector<EmbeddingSearchCandidate> history;  // in evaluation order

  // CSV: header "evaluation,mean_return,x0,...,x{n-1}", one row per candidate.
  void writeHistoryCsv(std::ostream& out) const;
};

// The search box in z-space, μ ± sigmas·σ per dimension (d each).
struct EmbeddingBox {
  Eigen::VectorXd lower, upper;
};
EmbeddingBox marginalBox(const Eigen::VectorXd& mean, const Eigen::VectorXd& stddev, double sigmas);

// Maximizes evaluate over box^S (the per-z box tiled sequence_length times). Throws std::invalid_argument
// for an invalid config or box (sizes differ, empty, non-finite, lower ≥ upper in a dimension: the message
// names the dimension). Draws episodes_per_candidate search seeds, fresh_episodes fresh seeds and NLopt's
// seed from rng, in that order.
EmbeddingSearchResult searchEmbedding(const EmbeddingSearchConfig& config, const EmbeddingBox& box,
                                      const EvaluateReturn& evaluate, std::mt19937_64& rng);

}  // namespace skillspace::agent
