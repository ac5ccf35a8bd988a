// Embedding search (`nlopt-search`): known maxima found within the budget, common seeds for every
// candidate, fresh seeds for the winner, sequence search, budget and config checks.
#include "agent/embedding_search.h"

#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <sstream>

namespace skillspace::agent {
namespace {

double gaussOf(std::uint64_t seed, int k) {
  std::mt19937_64 g(seed * 7919ULL + static_cast<std::uint64_t>(k));
  return std::normal_distribution<double>(0.0, 1.0)(g);
}

// −|x − x*|² plus a smooth ripple keyed on the episode seeds: with common seeds the objective is a
// deterministic function of x whose maximum is near x*.
EvaluateReturn noisyQuadratic(const Eigen::VectorXd& x_star) {
  return [x_star](const Eigen::VectorXd& x, const EpisodeSeeds& seeds) {
    double ripple = 0;
    for (std::uint64_t s : seeds) {
      Eigen::VectorXd a(x.size());
      for (Eigen::Index i = 0; i < x.size(); ++i) a(i) = gaussOf(s, static_cast<int>(i));
      ripple += 0.3 * std::sin(a.dot(x) + 6.28 * gaussOf(s, 99));
    }
    return -(x - x_star).squaredNorm() + ripple / static_cast<double>(seeds.size());
  };
}

EmbeddingBox unitBox(int d, double half_width = 3.0) {
  return marginalBox(Eigen::VectorXd::Zero(d), Eigen::VectorXd::Constant(d, half_width / 3.0), 3.0);
}

TEST(EmbeddingSearch, MarginalBoxIsMeanPlusMinusSigmas) {
  Eigen::VectorXd mean(2), stddev(2);
  mean << 1.0, -2.0;
  stddev << 0.5, 2.0;
  const EmbeddingBox box = marginalBox(mean, stddev, 3.0);
  EXPECT_EQ(box.lower, Eigen::Vector2d(-0.5, -8.0));
  EXPECT_EQ(box.upper, Eigen::Vector2d(2.5, 4.0));
}

TEST(EmbeddingSearch, FindsTheMaximumOfANoisyQuadraticWithCommonSeeds) {
  Eigen::VectorXd x_star(3);
  x_star << 0.7, -1.2, 0.4;
  const EvaluateReturn f = noisyQuadratic(x_star);
  std::vector<EpisodeSeeds> seen;
  const EvaluateReturn recorded = [&](const Eigen::VectorXd& x, const EpisodeSeeds& seeds) {
    seen.push_back(seeds);
    return f(x, seeds);
  };
  EmbeddingSearchConfig config;  // defaults: 2000 episodes, 10 per candidate
  std::mt19937_64 rng(3);
  const EmbeddingSearchResult r = searchEmbedding(config, unitBox(3), recorded, rng);

  EXPECT_LT((r.best - x_star).norm(), 0.3) << r.best.transpose();
  EXPECT_LE(r.evaluations, 200);
  EXPECT_EQ(r.episodes, r.evaluations * 10);
  ASSERT_EQ(static_cast<int>(r.history.size()), r.evaluations);
  // Every candidate saw the same seeds; the last call is the fresh re-evaluation, on other seeds.
  ASSERT_EQ(static_cast<int>(seen.size()), r.evaluations + 1);
  ASSERT_EQ(r.search_seeds.size(), 10u);
  for (int e = 0; e < r.evaluations; ++e) ASSERT_EQ(seen[e], r.search_seeds) << "candidate " << e;
  EXPECT_EQ(seen.back(), r.fresh_seeds);
  ASSERT_EQ(r.fresh_seeds.size(), 100u);
  std::set<std::uint64_t> search(r.search_seeds.begin(), r.search_seeds.end());
  for (std::uint64_t s : r.fresh_seeds) EXPECT_EQ(search.count(s), 0u);
  // The reported numbers are the winner's.
  double best_in_history = -1e300;
  for (const auto& c : r.history) best_in_history = std::max(best_in_history, c.mean_return);
  EXPECT_EQ(r.search_return, best_in_history);
  EXPECT_DOUBLE_EQ(r.fresh_return, f(r.best, r.fresh_seeds));
}

TEST(EmbeddingSearch, FindsTheHigherOfTwoBumpsIn3D) {
  Eigen::VectorXd a(3), b(3);
  a << 1.5, 1.2, -1.5;  // global: height 1
  b << -1.0, -1.0, 1.0;  // local: height 0.6, broader
  const EvaluateReturn f = [&](const Eigen::VectorXd& z, const EpisodeSeeds& seeds) {
    double noise = 0;
    for (std::uint64_t s : seeds) noise += 0.02 * gaussOf(s, 0);
    return std::exp(-(z - a).squaredNorm() / (2 * 0.7 * 0.7)) + 0.6 * std::exp(-(z - b).squaredNorm() / 2.0) +
           noise / static_cast<double>(seeds.size());
  };
  for (std::uint64_t seed : {1, 2, 3}) {
    std::mt19937_64 rng(seed);
    const EmbeddingSearchResult r = searchEmbedding(EmbeddingSearchConfig{}, unitBox(3), f, rng);
    EXPECT_LT((r.best - a).norm(), 0.15) << "seed " << seed << ": " << r.best.transpose();
    EXPECT_LE(r.evaluations, 200);
  }
}

TEST(EmbeddingSearch, SearchesASequenceOfTwoZs) {
  Eigen::VectorXd x_star(6);
  x_star << 0.7, -1.2, 0.4, -0.5, 1.0, 2.0;  // z_1 = x*(0:3), z_2 = x*(3:6)
  EmbeddingSearchConfig config;
  config.sequence_length = 2;
  int calls = 0;
  const EvaluateReturn f = noisyQuadratic(x_star);
  std::mt19937_64 rng(11);
  const EmbeddingSearchResult r = searchEmbedding(
      config, unitBox(3),
      [&](const Eigen::VectorXd& x, const EpisodeSeeds& seeds) {
        EXPECT_EQ(x.size(), 6);
        ++calls;
        return f(x, seeds);
      },
      rng);
  ASSERT_EQ(r.best.size(), 6);
  EXPECT_LT((r.best - x_star).norm(), 0.4) << r.best.transpose();
  EXPECT_EQ(calls, r.evaluations + 1);
}

TEST(EmbeddingSearch, NeverExceedsTheBudgetAndStaysInTheBox) {
  Eigen::VectorXd x_star = Eigen::VectorXd::Constant(3, 2.9);  // near a corner
  const EvaluateReturn f = noisyQuadratic(x_star);
  const EmbeddingBox box = unitBox(3, 2.0);
  for (const char* algorithm : {"crs2", "bobyqa", "direct", "sbplx", "crs2-bobyqa", "direct-bobyqa"}) {
    for (int budget : {20, 95, 400, 1000}) {
      EmbeddingSearchConfig config;
      config.algorithm = algorithm;
      config.budget_episodes = budget;
      config.episodes_per_candidate = 5;
      config.xtol = 0.0;  // no early stop: the budget is the only limit
      int calls = 0;
      std::mt19937_64 rng(budget);
      const EmbeddingSearchResult r = searchEmbedding(
          config, box,
          [&](const Eigen::VectorXd& x, const EpisodeSeeds& seeds) {
            ++calls;
            EXPECT_TRUE((x.array() >= box.lower.array()).all() && (x.array() <= box.upper.array()).all());
            return f(x, seeds);
          },
          rng);
      EXPECT_LE(r.evaluations, budget / 5) << algorithm << " budget " << budget;
      EXPECT_LE(r.episodes, budget) << algorithm;
      EXPECT_EQ(calls, r.evaluations + 1) << algorithm;
    }
  }
}

TEST(EmbeddingSearch, IsReproducibleForTheSameRngState) {
  const EvaluateReturn f = noisyQuadratic(Eigen::Vector3d(0.3, 0.2, -0.1));
  for (const char* algorithm : {"crs2", "crs2-bobyqa"}) {
    EmbeddingSearchConfig config;
    config.algorithm = algorithm;
    std::mt19937_64 rng1(5), rng2(5);
    const EmbeddingSearchResult r1 = searchEmbedding(config, unitBox(3), f, rng1);
    const EmbeddingSearchResult r2 = searchEmbedding(config, unitBox(3), f, rng2);
    ASSERT_EQ(r1.history.size(), r2.history.size()) << algorithm;
    for (std::size_t e = 0; e < r1.history.size(); ++e) ASSERT_EQ(r1.history[e].x, r2.history[e].x) << algorithm;
    EXPECT_EQ(r1.search_seeds, r2.search_seeds);
  }
}

TEST(EmbeddingSearch, NonFiniteReturnsCountAsTheWorst) {
  const EvaluateReturn f = [](const Eigen::VectorXd& z, const EpisodeSeeds&) {
    if (z(0) > 1.0) return std::numeric_limits<double>::quiet_NaN();  // e.g. a diverged simulation
    return -(z - Eigen::Vector2d(0.5, -0.5)).squaredNorm();
  };
  std::mt19937_64 rng(1);
  const EmbeddingSearchResult r = searchEmbedding(EmbeddingSearchConfig{}, unitBox(2), f, rng);
  EXPECT_TRUE(std::isfinite(r.search_return));
  EXPECT_LT((r.best - Eigen::Vector2d(0.5, -0.5)).norm(), 0.1);
}

TEST(EmbeddingSearch, CallbackExceptionsPropagateUnchanged) {
  std::mt19937_64 rng(1);
  try {
    searchEmbedding(EmbeddingSearchConfig{}, unitBox(2),
                    [](const Eigen::VectorXd&, const EpisodeSeeds&) -> double {
                      throw std::logic_error("scene exploded");
                    },
                    rng);
    FAIL();
  } catch (const std::logic_error& e) {
    EXPECT_STREQ(e.what(), "scene exploded");
  }
}

TEST(EmbeddingSearch, HistoryCsvHasOneRowPerCandidate) {
  EmbeddingSearchConfig config;
  config.budget_episodes = 40;
  std::mt19937_64 rng(1);
  const EmbeddingSearchResult r = searchEmbedding(config, unitBox(2), noisyQuadratic(Eigen::Vector2d(0, 0)), rng);
  std::ostringstream csv;
  r.writeHistoryCsv(csv);
  std::istringstream in(csv.str());
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "evaluation,mean_return,x0,x1");
  int rows = 0;
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, r.evaluations);
}

std::string invalidMessage(const EmbeddingSearchConfig& config) {
  try {
    config.validate();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(accepted)";
}

TEST(EmbeddingSearchConfig, ErrorsNameTheKey) {
  EXPECT_EQ(invalidMessage(EmbeddingSearchConfig{}), "(accepted)");
  EmbeddingSearchConfig c;
  c.algorithm = "cmaes";
  EXPECT_EQ(invalidMessage(c),
            "config: nlopt_search.algorithm must be one of crs2, bobyqa, direct, sbplx, crs2-bobyqa, "
            "direct-bobyqa, got \"cmaes\"");
  c = {};
  c.episodes_per_candidate = 0;
  EXPECT_EQ(invalidMessage(c), "config: nlopt_search.episodes_per_candidate must be in [1, 1000000], got 0");
  c = {};
  c.box_sigmas = std::nan("");
  EXPECT_NE(invalidMessage(c).find("nlopt_search.box_sigmas"), std::string::npos);
  c = {};
  c.local_fraction = 1.5;
  EXPECT_NE(invalidMessage(c).find("nlopt_search.local_fraction must be in [0, 1]"), std::string::npos);
  c = {};
  c.budget_episodes = 15;
  EXPECT_NE(invalidMessage(c).find("nlopt_search.budget_episodes (15) must allow at least 2 candidates"),
            std::string::npos);
  c = {};
  c.population = 3;
  std::mt19937_64 rng(1);
  const EvaluateReturn f = noisyQuadratic(Eigen::Vector3d::Zero());
  try {
    searchEmbedding(c, unitBox(3), f, rng);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("nlopt_search.population"), std::string::npos) << e.what();
  }
}

TEST(EmbeddingSearch, BadBoxesNameTheDimension) {
  std::mt19937_64 rng(1);
  const EvaluateReturn f = noisyQuadratic(Eigen::Vector3d::Zero());
  EmbeddingBox flat = unitBox(3);
  flat.upper(1) = flat.lower(1);  // a zero marginal σ
  try {
    searchEmbedding(EmbeddingSearchConfig{}, flat, f, rng);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("box dimension 1"), std::string::npos) << e.what();
  }
  EmbeddingBox mismatched{Eigen::VectorXd::Zero(3), Eigen::VectorXd::Ones(2)};
  EXPECT_THROW(searchEmbedding(EmbeddingSearchConfig{}, mismatched, f, rng), std::invalid_argument);
}

}  // namespace
}  // namespace skillspace::agent
