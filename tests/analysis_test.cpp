// Analysis: the KL matrix against Monte Carlo, skill counting, goal coverage, inference error,
// seed aggregation.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "analysis/aggregate.h"
#include "analysis/embedding_kl.h"
#include "analysis/goal_coverage.h"
#include "analysis/inference_error.h"

using namespace skillspace::analysis;

TEST(EmbeddingKl, GaussianMatrixMatchesMonteCarlo) {
  EmbeddingParams p;
  p.family = skillspace::agent::Family::kGaussian;
  p.mean = Eigen::MatrixXd(2, 3);
  p.mean << 0.0, 1.0, 0.1, 0.5, -0.5, 0.4;
  p.log_std = Eigen::MatrixXd(2, 3);
  p.log_std << -0.2, 0.3, -0.1, 0.0, -0.4, 0.1;
  const Eigen::MatrixXd K = calcKlMatrix(p);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0, 1);
  const int N = 200000;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double s = 0, s2 = 0;
      for (int k = 0; k < N; ++k) {
        double lr = 0;
        for (int d = 0; d < 2; ++d) {
          const double x = p.mean(d, i) + std::exp(p.log_std(d, i)) * n(rng);
          auto logn = [&](int t) {
            const double z = (x - p.mean(d, t)) / std::exp(p.log_std(d, t));
            return -0.5 * z * z - p.log_std(d, t);
          };
          lr += logn(i) - logn(j);
        }
        s += lr, s2 += lr * lr;
      }
      const double mc = s / N, se = std::sqrt((s2 / N - mc * mc) / N);
      EXPECT_NEAR(K(i, j), mc, 4 * se + 1e-12) << i << "," << j;
    }
  EXPECT_EQ(K(1, 1), 0.0);
  EXPECT_GT(K(0, 1), 0.1);
}

TEST(EmbeddingKl, BernoulliMatrixMatchesEnumeration) {
  EmbeddingParams p;
  p.family = skillspace::agent::Family::kBernoulli;
  p.logits = Eigen::MatrixXd(2, 2);
  p.logits << 2.0, -1.0, 0.5, 0.3;
  const Eigen::MatrixXd K = calcKlMatrix(p);
  auto prob = [&](int t, int z0, int z1) {
    double pr = 1;
    const int z[2] = {z0, z1};
    for (int d = 0; d < 2; ++d) {
      const double q = 1 / (1 + std::exp(-p.logits(d, t)));
      pr *= z[d] ? q : 1 - q;
    }
    return pr;
  };
  double kl = 0;
  for (int a = 0; a < 2; ++a)
    for (int b = 0; b < 2; ++b) kl += prob(0, a, b) * std::log(prob(0, a, b) / prob(1, a, b));
  EXPECT_NEAR(K(0, 1), kl, 1e-12);
}

TEST(SkillCount, GroupsTasksWithSmallSymmetricKl) {
  Eigen::MatrixXd K(4, 4);
  K << 0, 9, 0.01, 8,  //
      9, 0, 7, 6,      //
      0.02, 7, 0, 8,   //
      8, 6, 8, 0;
  EXPECT_EQ(groupSkills(K, 0.1), (std::vector<int>{0, 1, 0, 2}));
  EXPECT_EQ(countSkills(K, 0.1), 3);
  EXPECT_EQ(countSkills(K, 100), 1);
  EXPECT_EQ(countSkills(K, 0.001), 4);
}

TEST(GoalCoverage, CountsFinalPositionsPerGoal) {
  const std::vector<GoalRegion> goals = {{1, 0, 0.3}, {0, 1, 0.3}, {-1, 0, 0.3}, {0, -1, 0.3}};
  std::vector<Eigen::Vector2d> ends;
  for (int i = 0; i < 10; ++i) ends.emplace_back(1.1, 0.1);
  for (int i = 0; i < 9; ++i) ends.emplace_back(-0.9, 0.0);
  ends.emplace_back(0.0, 0.8);   // one stray rollout: 5 %, exactly the threshold
  ends.emplace_back(0.0, 0.0);   // none
  const Coverage c = calcCoverage(ends, goals, 0.05);
  EXPECT_NEAR(c.fraction[0], 10.0 / 21, 1e-12);
  EXPECT_NEAR(c.fraction[2], 9.0 / 21, 1e-12);
  EXPECT_NEAR(c.fraction[3], 0.0, 1e-12);
  EXPECT_NEAR(c.none_fraction, 1.0 / 21, 1e-12);
  EXPECT_EQ(c.distinct_goals, 2);  // 1/21 < 0.05
  EXPECT_EQ(goalReached({0, -1.29}, goals), 3);
  EXPECT_EQ(goalReached({0, -1.31}, goals), -1);
}

TEST(InferenceError, AveragesAbsoluteErrorOverDimensions) {
  Eigen::MatrixXd q(2, 3);
  q << 0.0, 1.0, 2.0, 1.0, 1.0, 1.0;
  const auto e = calcInferenceError(q, Eigen::Vector2d(1.0, -1.0));
  ASSERT_EQ(e.size(), 3u);
  EXPECT_DOUBLE_EQ(e[0], 1.5);
  EXPECT_DOUBLE_EQ(e[1], 1.0);
  EXPECT_DOUBLE_EQ(e[2], 1.5);
  EXPECT_THROW(calcInferenceError(q, Eigen::Vector3d::Zero()), std::invalid_argument);
}

TEST(InferenceError, TheTaskMeanPredictorsScaledErrorMatchesMonteCarlo) {
  // z ~ N(μ, diag σ²) predicted by μ alone: the σ-scaled error of calcInferenceError averages √(2/π), whatever
  // μ and σ; the raw error averages σ √(2/π), so it is the σ-scaled one that has a task-free reference.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 1);
  const Eigen::Vector3d mu(2.5, -1.0, 0.3), sigma(0.5, 2.0, 0.1);
  double sum = 0;
  const int N = 200000;
  for (int i = 0; i < N; ++i) {
    const Eigen::Vector3d z = mu + sigma.cwiseProduct(Eigen::Vector3d(n(rng), n(rng), n(rng)));
    sum += calcInferenceError(Eigen::MatrixXd(mu), z, sigma)[0];
  }
  // standard error of the mean: sd(|ε|)/√(3N) ≈ 0.6/775 ≈ 8e-4
  EXPECT_NEAR(sum / N, taskMeanPredictorScaledError(), 4e-3);
  EXPECT_NEAR(taskMeanPredictorScaledError(), 0.7979, 1e-4);
}

TEST(Aggregate, MeanStdAndStudentTInterval) {
  const Aggregate a = aggregate({1, 2, 3, 4, 5});
  EXPECT_DOUBLE_EQ(a.mean, 3);
  EXPECT_NEAR(a.std, std::sqrt(2.5), 1e-12);
  EXPECT_NEAR(a.ci95_high - a.mean, 2.7764 * std::sqrt(2.5) / std::sqrt(5.0), 1e-4);
  const Aggregate one = aggregate({7});
  EXPECT_EQ(one.ci95_low, 7);
  EXPECT_EQ(one.std, 0);
  EXPECT_NEAR(studentT975(1000), 1.9623, 1e-3);
}
