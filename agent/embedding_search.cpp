// Derivative-free embedding search with NLopt (beyond the paper; docs/DESIGN.md "Beyond the paper").
#include "agent/embedding_search.h"
#include "agent/config_check.h"

#include <nlopt.hpp>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <ostream>
#include <sstream>
#include <unordered_set>

namespace skillspace::agent {
namespace {

std::string describe(nlopt::result r) {
  switch (r) {
    case nlopt::SUCCESS: return "success";
    case nlopt::STOPVAL_REACHED: return "stopval reached";
    case nlopt::FTOL_REACHED: return "ftol reached";
    case nlopt::XTOL_REACHED: return "xtol reached";
    case nlopt::MAXEVAL_REACHED: return "maxeval reached";
    case nlopt::MAXTIME_REACHED: return "maxtime reached";
    case nlopt::FORCED_STOP: return "budget exhausted";
    case nlopt::ROUNDOFF_LIMITED: return "roundoff limited";
    default: return "nlopt result " + std::to_string(static_cast<int>(r));
  }
}

// The evaluation budget and the history, shared by the phases of one search.
struct SearchState {
  const EvaluateReturn* evaluate;
  const EpisodeSeeds* seeds;
  Eigen::VectorXd lower, upper;
  int max_evaluations;
  int phase_end;  // the current phase may evaluate up to here
  std::vector<EmbeddingSearchCandidate> history;
  int best = -1;
  double worst_finite = std::numeric_limits<double>::infinity();
  std::exception_ptr error;  // the caller's exception, rethrown after NLopt returns
};

double objective(const std::vector<double>& xv, std::vector<double>& /*grad*/, void* data) {
  auto& st = *static_cast<SearchState*>(data);
  if (static_cast<int>(st.history.size()) >= st.phase_end) throw nlopt::forced_stop();
  // NLopt keeps to the bounds; clamp anyway so the caller never sees a z outside the box.
  Eigen::VectorXd x = Eigen::Map<const Eigen::VectorXd>(xv.data(), static_cast<Eigen::Index>(xv.size()));
  x = x.cwiseMax(st.lower).cwiseMin(st.upper);
  double r;
  try {
    r = (*st.evaluate)(x, *st.seeds);
  } catch (...) {
    st.error = std::current_exception();
    throw nlopt::forced_stop();
  }
  st.history.push_back({x, r});
  if (!std::isfinite(r)) {
    // The worst candidate so far, by a margin, but finite: model-based methods break on ±inf.
    const double worst = std::isfinite(st.worst_finite) ? st.worst_finite : 0.0;
    return worst - 1.0 - std::abs(worst);
  }
  st.worst_finite = std::min(st.worst_finite, r);
  if (st.best < 0 || r > st.history[st.best].mean_return) st.best = static_cast<int>(st.history.size()) - 1;
  return r;
}

// Runs one NLopt phase of up to `evaluations` candidates from x0; returns NLopt's stop reason.
std::string runPhase(nlopt::algorithm algorithm, const EmbeddingSearchConfig& config, const Eigen::VectorXd& x0,
                     double initial_step_fraction, int evaluations, SearchState& st) {
  const auto n = static_cast<unsigned>(x0.size());
  nlopt::opt opt(algorithm, n);
  const Eigen::VectorXd width = st.upper - st.lower;
  opt.set_lower_bounds(std::vector<double>(st.lower.data(), st.lower.data() + n));
  opt.set_upper_bounds(std::vector<double>(st.upper.data(), st.upper.data() + n));
  const Eigen::VectorXd step = initial_step_fraction * width;
  opt.set_initial_step(std::vector<double>(step.data(), step.data() + n));
  if (config.xtol > 0) {
    const Eigen::VectorXd xtol = config.xtol * width;
    opt.set_xtol_abs(std::vector<double>(xtol.data(), xtol.data() + n));
  }
  if (algorithm == nlopt::GN_CRS2_LM && config.population > 0) opt.set_population(config.population);
  st.phase_end = std::min(st.max_evaluations, static_cast<int>(st.history.size()) + evaluations);
  opt.set_maxeval(st.phase_end - static_cast<int>(st.history.size()));
  opt.set_max_objective(objective, &st);

  std::vector<double> x(x0.data(), x0.data() + n);
  double f = 0;
  try {
    return describe(opt.optimize(x, f));
  } catch (const nlopt::forced_stop&) {
    if (st.error) std::rethrow_exception(st.error);
    return describe(nlopt::FORCED_STOP);
  } catch (const nlopt::roundoff_limited&) {
    return describe(nlopt::ROUNDOFF_LIMITED);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("searchEmbedding: NLopt refused the problem: ") + e.what());
  } catch (const std::runtime_error& e) {
    // NLOPT_FAILURE after some evaluations: keep what was found.
    if (st.history.empty()) throw std::runtime_error(std::string("searchEmbedding: NLopt failed: ") + e.what());
    return std::string("nlopt failure: ") + e.what();
  }
}

EpisodeSeeds drawSeeds(int count, std::mt19937_64& rng, std::unordered_set<std::uint64_t>& used) {
  EpisodeSeeds seeds;
  seeds.reserve(static_cast<std::size_t>(count));
  while (static_cast<int>(seeds.size()) < count) {
    const std::uint64_t s = rng();
    if (used.insert(s).second) seeds.push_back(s);
  }
  return seeds;
}

}  // namespace

void EmbeddingSearchConfig::validate() const {
  checkConfigRanges(*this, "nlopt_search");
  if (maxEvaluations() < 2)
    throw std::invalid_argument("config: nlopt_search.budget_episodes (" + std::to_string(budget_episodes) +
                                ") must allow at least 2 candidates of nlopt_search.episodes_per_candidate (" +
                                std::to_string(episodes_per_candidate) + ") episodes");
}

EmbeddingBox marginalBox(const Eigen::VectorXd& mean, const Eigen::VectorXd& stddev, double sigmas) {
  if (mean.size() != stddev.size())
    throw std::invalid_argument("marginalBox: mean has " + std::to_string(mean.size()) + " entries, stddev " +
                                std::to_string(stddev.size()));
  return {mean - sigmas * stddev, mean + sigmas * stddev};
}

void EmbeddingSearchResult::writeHistoryCsv(std::ostream& out) const {
  out << "evaluation,mean_return";
  const Eigen::Index n = history.empty() ? 0 : history.front().x.size();
  for (Eigen::Index i = 0; i < n; ++i) out << ",x" << i;
  out << "\n";
  const auto precision = out.precision(17);
  for (std::size_t e = 0; e < history.size(); ++e) {
    out << e << "," << history[e].mean_return;
    for (Eigen::Index i = 0; i < n; ++i) out << "," << history[e].x(i);
    out << "\n";
  }
  out.precision(precision);
}

EmbeddingSearchResult searchEmbedding(const EmbeddingSearchConfig& config, const EmbeddingBox& box,
                                      const EvaluateReturn& evaluate, std::mt19937_64& rng) {
  config.validate();
  const Eigen::Index d = box.lower.size();
  if (d < 1 || box.upper.size() != d)
    throw std::invalid_argument("searchEmbedding: the box has " + std::to_string(box.lower.size()) +
                                " lower and " + std::to_string(box.upper.size()) + " upper bounds");
  for (Eigen::Index i = 0; i < d; ++i)
    if (!std::isfinite(box.lower(i)) || !std::isfinite(box.upper(i)) || !(box.lower(i) < box.upper(i)))
      throw std::invalid_argument("searchEmbedding: box dimension " + std::to_string(i) + " is [" +
                                  std::to_string(box.lower(i)) + ", " + std::to_string(box.upper(i)) +
                                  "]; it must be finite with lower < upper (a zero marginal σ?)");
  if (!evaluate) throw std::invalid_argument("searchEmbedding: no evaluate callback");
  const int S = config.sequence_length;
  const Eigen::Index n = S * d;
  if (config.population > 0 && config.population < n + 1)
    throw std::invalid_argument("config: nlopt_search.population must be 0 or at least the search dimension + 1 (" +
                                std::to_string(n + 1) + "), got " + std::to_string(config.population));

  EmbeddingSearchResult result;
  std::unordered_set<std::uint64_t> used;
  result.search_seeds = drawSeeds(config.episodes_per_candidate, rng, used);
  result.fresh_seeds = drawSeeds(config.fresh_episodes, rng, used);
  // NLopt's generator is global to the library (see the header).
  nlopt::srand(static_cast<unsigned long>(rng()));

  SearchState st;
  st.evaluate = &evaluate;
  st.seeds = &result.search_seeds;
  st.lower = box.lower.replicate(S, 1);
  st.upper = box.upper.replicate(S, 1);
  st.max_evaluations = config.maxEvaluations();
  const Eigen::VectorXd centre = 0.5 * (st.lower + st.upper);

  const std::string& a = config.algorithm;
  if (a == "crs2") {
    result.stop_reason = runPhase(nlopt::GN_CRS2_LM, config, centre, 0.25, st.max_evaluations, st);
  } else if (a == "bobyqa") {
    result.stop_reason = runPhase(nlopt::LN_BOBYQA, config, centre, 0.25, st.max_evaluations, st);
  } else if (a == "direct") {
    result.stop_reason = runPhase(nlopt::GN_DIRECT_L, config, centre, 0.25, st.max_evaluations, st);
  } else if (a == "sbplx") {
    result.stop_reason = runPhase(nlopt::LN_SBPLX, config, centre, 0.25, st.max_evaluations, st);
  } else {  // crs2-bobyqa, direct-bobyqa
    const nlopt::algorithm global = a == "direct-bobyqa" ? nlopt::GN_DIRECT_L : nlopt::GN_CRS2_LM;
    // BOBYQA needs 2n + 1 points for its first model; below that the local phase is not worth starting.
    int local = static_cast<int>(std::lround(config.local_fraction * st.max_evaluations));
    if (local < 2 * n + 2) local = 0;
    result.stop_reason = runPhase(global, config, centre, 0.25, st.max_evaluations - local, st);
    // Continue locally from the global phase's best with whatever is left (crs2 may stop early on xtol).
    const int left = st.max_evaluations - static_cast<int>(st.history.size());
    if (st.best >= 0 && left >= 2 * n + 2)
      result.stop_reason += "; " + runPhase(nlopt::LN_BOBYQA, config, st.history[st.best].x, 0.05, left, st);
  }
  if (st.best < 0) throw std::runtime_error("searchEmbedding: no candidate had a finite mean return");

  result.history = std::move(st.history);
  result.evaluations = static_cast<int>(result.history.size());
  result.episodes = result.evaluations * config.episodes_per_candidate;
  result.best = result.history[st.best].x;
  result.search_return = result.history[st.best].mean_return;
  result.fresh_return = evaluate(result.best, result.fresh_seeds);
  return result;
}

}  // namespace skillspace::agent
