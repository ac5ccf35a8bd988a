// Tests of the distributions of sections 3-4 / appendix A.2-A.3 (agent/distributions.h): every backward
// formula against central finite differences in double, closed-form entropies and KLs against exact
// enumeration (Bernoulli) and Monte Carlo estimates within 4 standard errors, the Concrete relaxation's
// straight-through path, clamps and saturated logits.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "agent/distributions.h"

namespace skillspace::agent {
namespace {

using MatrixD = Eigen::MatrixXd;
using RowD = Eigen::RowVectorXd;
using VectorD = Eigen::VectorXd;
using Gaussian = DiagGaussian<double>;
using Bits = Bernoulli<double>;

constexpr double kGradTol = 1e-5;  // relative error of analytic vs central-difference gradients
constexpr double kSigmas = 4.0;    // Monte Carlo tolerance in standard errors

MatrixD randomMatrix(Eigen::Index rows, Eigen::Index cols, std::mt19937_64& rng, double scale = 1.0) {
  std::normal_distribution<double> normal(0.0, scale);
  MatrixD m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = normal(rng);
  return m;
}

// ∂f/∂M by central differences (f(M + h E_ij) − f(M − h E_ij)) / 2h, perturbing m in place.
MatrixD centralDifferences(const std::function<double()>& f, MatrixD& m, double h = 1e-6) {
  MatrixD grad(m.rows(), m.cols());
  for (Eigen::Index i = 0; i < m.size(); ++i) {
    const double saved = m.data()[i];
    m.data()[i] = saved + h;
    const double plus = f();
    m.data()[i] = saved - h;
    const double minus = f();
    m.data()[i] = saved;
    grad.data()[i] = (plus - minus) / (2 * h);
  }
  return grad;
}

// ‖a − b‖ / max(‖a‖, ‖b‖) ≤ kGradTol, and each entry relative to max(|a|, |b|, 1e-3).
void expectClose(const MatrixD& analytic, const MatrixD& numeric, const char* what) {
  SCOPED_TRACE(what);
  ASSERT_EQ(analytic.rows(), numeric.rows());
  ASSERT_EQ(analytic.cols(), numeric.cols());
  const double scale = std::max({analytic.norm(), numeric.norm(), 1e-12});
  EXPECT_LE((analytic - numeric).norm() / scale, kGradTol) << "analytic\n" << analytic << "\nnumeric\n" << numeric;
  for (Eigen::Index i = 0; i < analytic.size(); ++i) {
    const double floor = std::max({std::abs(analytic.data()[i]), std::abs(numeric.data()[i]), 1e-3});
    EXPECT_LE(std::abs(analytic.data()[i] - numeric.data()[i]) / floor, kGradTol) << "entry " << i;
  }
}

// Mean and standard error of the mean of a row of samples.
struct Estimate {
  double mean;
  double standard_error;
};
Estimate monteCarlo(const RowD& samples) {
  const double mean = samples.mean();
  const double variance = (samples.array() - mean).square().sum() / double(samples.size() - 1);
  return {mean, std::sqrt(variance / double(samples.size()))};
}

// ------------------------------------------------------------------------------------------- Gaussian

struct GaussianCase {
  MatrixD x, mu, log_std, mu_q, log_std_q;
  RowD weights;  // upstream gradient of the per-sample results
};

GaussianCase makeGaussianCase(std::uint64_t seed, int d = 3, int n = 4) {
  std::mt19937_64 rng(seed);
  GaussianCase c;
  c.mu = randomMatrix(d, n, rng);
  c.log_std = randomMatrix(d, n, rng, 0.5);
  c.x = c.mu + randomMatrix(d, n, rng);
  c.mu_q = randomMatrix(d, n, rng);
  c.log_std_q = randomMatrix(d, n, rng, 0.5);
  c.weights = randomMatrix(1, n, rng);
  return c;
}

double weighted(const RowD& values, const RowD& weights) { return values.dot(weights); }

TEST(DiagGaussian, LogDensityIsTheSumOfUnivariateNormalLogDensities) {
  GaussianCase c = makeGaussianCase(1);
  RowD log_p(c.x.cols());
  Gaussian::logDensity(c.x, c.mu, c.log_std, log_p);
  for (Eigen::Index j = 0; j < c.x.cols(); ++j) {
    double expected = 0.0;
    for (Eigen::Index i = 0; i < c.x.rows(); ++i) {
      const double sigma = std::exp(c.log_std(i, j));
      const double r = (c.x(i, j) - c.mu(i, j)) / sigma;
      expected += std::log(std::exp(-0.5 * r * r) / (sigma * std::sqrt(2.0 * M_PI)));
    }
    EXPECT_NEAR(log_p(j), expected, 1e-12);
  }
}

TEST(DiagGaussian, LogDensityBackwardMatchesCentralFiniteDifferences) {
  GaussianCase c = makeGaussianCase(2);
  const Eigen::Index d = c.x.rows(), n = c.x.cols();
  MatrixD grad_x = MatrixD::Zero(d, n), grad_mu = MatrixD::Zero(d, n), grad_log_std = MatrixD::Zero(d, n);
  Gaussian::logDensityBackward(c.x, c.mu, c.log_std, c.weights, grad_x, grad_mu, grad_log_std);
  const auto loss = [&] {
    RowD log_p(n);
    Gaussian::logDensity(c.x, c.mu, c.log_std, log_p);
    return weighted(log_p, c.weights);
  };
  expectClose(grad_x, centralDifferences(loss, c.x), "d/dx");
  expectClose(grad_mu, centralDifferences(loss, c.mu), "d/dmu");
  expectClose(grad_log_std, centralDifferences(loss, c.log_std), "d/dlog_std");
}

TEST(DiagGaussian, BackwardFunctionsAddToTheirOutputsAndSkipEmptyOnes) {
  GaussianCase c = makeGaussianCase(3);
  const Eigen::Index d = c.x.rows(), n = c.x.cols();
  MatrixD once = MatrixD::Zero(d, n), twice = MatrixD::Zero(d, n), none;
  Gaussian::logDensityBackward(c.x, c.mu, c.log_std, c.weights, none, once, none);
  Gaussian::logDensityBackward(c.x, c.mu, c.log_std, c.weights, none, twice, none);
  Gaussian::logDensityBackward(c.x, c.mu, c.log_std, c.weights, none, twice, none);
  EXPECT_LE((twice - 2.0 * once).norm(), 1e-12 * once.norm());
  EXPECT_GT(once.norm(), 0.0);
}

TEST(DiagGaussian, ReparameterizedSampleBackwardMatchesCentralFiniteDifferences) {
  GaussianCase c = makeGaussianCase(4);
  const Eigen::Index d = c.x.rows(), n = c.x.cols();
  std::mt19937_64 rng(40);
  MatrixD eps(d, n);
  Gaussian::sampleNoise(rng, eps);
  const MatrixD upstream = randomMatrix(d, n, rng);
  MatrixD grad_mu = MatrixD::Zero(d, n), grad_log_std = MatrixD::Zero(d, n);
  Gaussian::sampleBackward(c.log_std, eps, upstream, grad_mu, grad_log_std);
  const auto loss = [&] {
    MatrixD x(d, n);
    Gaussian::sample(c.mu, c.log_std, eps, x);
    return (x.array() * upstream.array()).sum();
  };
  expectClose(grad_mu, centralDifferences(loss, c.mu), "d/dmu");
  expectClose(grad_log_std, centralDifferences(loss, c.log_std), "d/dlog_std");
}

TEST(DiagGaussian, SamplesHaveTheDistributionsMeanAndStandardDeviation) {
  const int n = 100000;
  std::mt19937_64 rng(5);
  const MatrixD mu = (MatrixD(2, 1) << 0.7, -1.5).finished().replicate(1, n);
  const MatrixD log_std = (MatrixD(2, 1) << std::log(0.3), std::log(2.0)).finished().replicate(1, n);
  MatrixD eps(2, n), x(2, n);
  Gaussian::sampleNoise(rng, eps);
  Gaussian::sample(mu, log_std, eps, x);
  for (int i = 0; i < 2; ++i) {
    const Estimate mean = monteCarlo(x.row(i));
    const double sigma = std::exp(log_std(i, 0));
    EXPECT_NEAR(mean.mean, mu(i, 0), kSigmas * mean.standard_error);
    // the sample variance of n normals has relative standard error sqrt(2/(n−1))
    const double variance = (x.row(i).array() - mean.mean).square().sum() / (n - 1);
    EXPECT_NEAR(variance, sigma * sigma, kSigmas * sigma * sigma * std::sqrt(2.0 / (n - 1)));
  }
}

TEST(DiagGaussian, EntropyMatchesAMonteCarloEstimateOfMinusTheMeanLogDensity) {
  const int n = 200000;
  std::mt19937_64 rng(6);
  const MatrixD mu = (MatrixD(3, 1) << 0.1, 2.0, -1.0).finished().replicate(1, n);
  const MatrixD log_std = (MatrixD(3, 1) << -1.0, 0.3, 1.2).finished().replicate(1, n);
  MatrixD eps(3, n), x(3, n);
  Gaussian::sampleNoise(rng, eps);
  Gaussian::sample(mu, log_std, eps, x);
  RowD log_p(n), h(1);
  Gaussian::logDensity(x, mu, log_std, log_p);
  Gaussian::entropy(log_std.leftCols(1), h);
  const Estimate estimate = monteCarlo(-log_p);
  EXPECT_NEAR(h(0), estimate.mean, kSigmas * estimate.standard_error);
  EXPECT_NEAR(h(0), 3 * 0.5 * std::log(2 * M_PI * M_E) + (-1.0 + 0.3 + 1.2), 1e-12);
}

TEST(DiagGaussian, EntropyBackwardMatchesCentralFiniteDifferences) {
  GaussianCase c = makeGaussianCase(7);
  MatrixD grad_log_std = MatrixD::Zero(c.log_std.rows(), c.log_std.cols());
  Gaussian::entropyBackward(c.weights, grad_log_std);
  const auto loss = [&] {
    RowD h(c.log_std.cols());
    Gaussian::entropy(c.log_std, h);
    return weighted(h, c.weights);
  };
  expectClose(grad_log_std, centralDifferences(loss, c.log_std), "d/dlog_std");
}

TEST(DiagGaussian, KlMatchesAMonteCarloEstimateAndVanishesForEqualArguments) {
  const int n = 200000;
  std::mt19937_64 rng(8);
  const MatrixD mu_p = (MatrixD(3, 1) << 0.0, 1.0, -0.5).finished().replicate(1, n);
  const MatrixD log_std_p = (MatrixD(3, 1) << 0.0, -0.5, 0.4).finished().replicate(1, n);
  const MatrixD mu_q = (MatrixD(3, 1) << 0.5, 0.0, -0.5).finished().replicate(1, n);
  const MatrixD log_std_q = (MatrixD(3, 1) << 0.3, 0.0, 0.0).finished().replicate(1, n);
  MatrixD eps(3, n), x(3, n);
  Gaussian::sampleNoise(rng, eps);
  Gaussian::sample(mu_p, log_std_p, eps, x);
  RowD log_p(n), log_q(n), kl(1), kl_self(1);
  Gaussian::logDensity(x, mu_p, log_std_p, log_p);
  Gaussian::logDensity(x, mu_q, log_std_q, log_q);
  Gaussian::kl(mu_p.leftCols(1), log_std_p.leftCols(1), mu_q.leftCols(1), log_std_q.leftCols(1), kl);
  const Estimate estimate = monteCarlo(log_p - log_q);
  EXPECT_NEAR(kl(0), estimate.mean, kSigmas * estimate.standard_error);
  EXPECT_GT(kl(0), 0.1);
  Gaussian::kl(mu_p.leftCols(1), log_std_p.leftCols(1), mu_p.leftCols(1), log_std_p.leftCols(1), kl_self);
  EXPECT_NEAR(kl_self(0), 0.0, 1e-14);
}

TEST(DiagGaussian, KlBackwardMatchesCentralFiniteDifferences) {
  GaussianCase c = makeGaussianCase(9);
  const Eigen::Index d = c.mu.rows(), n = c.mu.cols();
  MatrixD g_mu_p = MatrixD::Zero(d, n), g_ls_p = MatrixD::Zero(d, n), g_mu_q = MatrixD::Zero(d, n),
          g_ls_q = MatrixD::Zero(d, n);
  Gaussian::klBackward(c.mu, c.log_std, c.mu_q, c.log_std_q, c.weights, g_mu_p, g_ls_p, g_mu_q, g_ls_q);
  const auto loss = [&] {
    RowD kl(n);
    Gaussian::kl(c.mu, c.log_std, c.mu_q, c.log_std_q, kl);
    return weighted(kl, c.weights);
  };
  expectClose(g_mu_p, centralDifferences(loss, c.mu), "d/dmu_p");
  expectClose(g_ls_p, centralDifferences(loss, c.log_std), "d/dlog_std_p");
  expectClose(g_mu_q, centralDifferences(loss, c.mu_q), "d/dmu_q");
  expectClose(g_ls_q, centralDifferences(loss, c.log_std_q), "d/dlog_std_q");
}

TEST(DiagGaussian, WorksOnRowsOfALargerMatrixAndInFloat) {
  // A policy head [μ; log σ] in one matrix; per-sample results written into a row of another matrix.
  GaussianCase c = makeGaussianCase(10);
  MatrixD head(6, 4);
  head << c.mu, c.log_std;
  MatrixD results = MatrixD::Zero(2, 4);
  Gaussian::logDensity(c.x, head.topRows(3), head.bottomRows(3), results.row(1));
  RowD expected(4);
  Gaussian::logDensity(c.x, c.mu, c.log_std, expected);
  EXPECT_LE((results.row(1) - expected).norm(), 1e-14);
  EXPECT_EQ(results.row(0).norm(), 0.0);
  Eigen::RowVectorXf log_p_f(4);
  DiagGaussian<float>::logDensity(c.x.cast<float>(), c.mu.cast<float>(), c.log_std.cast<float>(), log_p_f);
  EXPECT_LE((log_p_f.cast<double>() - expected).cwiseAbs().maxCoeff(), 1e-5 * expected.cwiseAbs().maxCoeff());
}

// ---------------------------------------------------------------------------------------------- Clamp

TEST(Clamp, LimitsValuesAndPassesGradientsOnlyStrictlyInside) {
  MatrixD x(1, 5);
  x << -7.0, -5.0, 0.3, 2.0, 4.0;
  MatrixD y(1, 5);
  Clamp<double>::forward(x, -5.0, 2.0, y);
  MatrixD expected(1, 5);
  expected << -5.0, -5.0, 0.3, 2.0, 2.0;
  EXPECT_EQ((y - expected).norm(), 0.0);
  MatrixD grad_x = MatrixD::Constant(1, 5, 1.0);
  Clamp<double>::backward(x, -5.0, 2.0, MatrixD::Constant(1, 5, 3.0), grad_x);
  MatrixD expected_grad(1, 5);
  expected_grad << 1.0, 1.0, 4.0, 1.0, 1.0;  // added to the existing 1
  EXPECT_EQ((grad_x - expected_grad).norm(), 0.0);
}

TEST(Clamp, BackwardMatchesCentralFiniteDifferencesAwayFromTheBounds) {
  std::mt19937_64 rng(11);
  MatrixD x = randomMatrix(3, 6, rng, 3.0);
  for (Eigen::Index i = 0; i < x.size(); ++i)
    if (std::abs(std::abs(x.data()[i]) - 1.0) < 1e-3) x.data()[i] += 0.01;
  const MatrixD upstream = randomMatrix(3, 6, rng);
  MatrixD grad = MatrixD::Zero(3, 6);
  Clamp<double>::backward(x, -1.0, 1.0, upstream, grad);
  const auto loss = [&] {
    MatrixD y(3, 6);
    Clamp<double>::forward(x, -1.0, 1.0, y);
    return (y.array() * upstream.array()).sum();
  };
  const MatrixD numeric = centralDifferences(loss, x);
  EXPECT_LE((grad - numeric).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_GT((grad.array() == 0.0).count(), 0);  // some entries were outside
}

TEST(Clamp, InwardModePassesOnlyGradientsThatPointBackInside) {
  // x beyond the upper bound, beyond the lower bound, and inside; a descent step is x ← x − lr ∂L/∂x.
  MatrixD x(1, 6);
  x << 3.0, 3.0, -6.0, -6.0, 0.5, 2.0;
  MatrixD g(1, 6);
  g << 0.7, -0.7, -0.4, 0.4, 0.9, 0.2;
  MatrixD inward = MatrixD::Zero(1, 6), zero = MatrixD::Zero(1, 6);
  Clamp<double>::backward(x, -5.0, 2.0, g, inward, BoundGradient::kInward);
  Clamp<double>::backward(x, -5.0, 2.0, g, zero, BoundGradient::kZero);
  MatrixD expected(1, 6);
  // above hi: ∂L/∂x > 0 moves x down (passes), < 0 would push it up (blocked); below lo the mirror;
  // on the boundary hi with ∂L/∂x > 0 it passes too
  expected << 0.7, 0.0, -0.4, 0.0, 0.9, 0.2;
  EXPECT_EQ((inward - expected).norm(), 0.0);
  // the clamp's own derivative traps both outside entries
  MatrixD expected_zero(1, 6);
  expected_zero << 0.0, 0.0, 0.0, 0.0, 0.9, 0.0;
  EXPECT_EQ((zero - expected_zero).norm(), 0.0);
  EXPECT_EQ(Clamp<double>::countAtBound(x, -5.0, 2.0), 5);
}

TEST(Clamp, AParameterBeyondItsBoundComesBackUnderTheEntropyPullOnlyInInwardMode) {
  // One log σ beyond the lower bound −5 and the loss −α1 H = −α1 clamp(log σ) + const: with gradient
  // descent, the inward mode brings it back inside, the zero mode leaves it where it is.
  for (const BoundGradient mode : {BoundGradient::kInward, BoundGradient::kZero}) {
    MatrixD x = MatrixD::Constant(1, 1, -6.0);
    for (int k = 0; k < 200; ++k) {
      MatrixD y(1, 1), grad(1, 1);
      Clamp<double>::forward(x, -5.0, 2.0, y);
      grad.setZero();
      // ∂(−α1 y)/∂y = −α1 with α1 = 1: a descent step raises y
      Clamp<double>::backward(x, -5.0, 2.0, MatrixD::Constant(1, 1, -1.0), grad, mode);
      x -= 0.05 * grad;
    }
    if (mode == BoundGradient::kInward) EXPECT_GT(x(0, 0), -5.0);
    else EXPECT_EQ(x(0, 0), -6.0);
  }
}

// ------------------------------------------------------------------------------------------ Bernoulli

// All 2^d outcomes of d bits, one per column.
MatrixD allOutcomes(int d) {
  MatrixD z(d, 1 << d);
  for (int j = 0; j < (1 << d); ++j)
    for (int i = 0; i < d; ++i) z(i, j) = (j >> i) & 1;
  return z;
}

TEST(Bernoulli, PmfSumsToOneOverAllOutcomes) {
  const VectorD logits = (VectorD(3) << 1.3, -0.4, 4.0).finished();
  const MatrixD z = allOutcomes(3);
  RowD log_p(8);
  Bits::logPmf(z, logits.replicate(1, 8), log_p);
  EXPECT_NEAR(log_p.array().exp().sum(), 1.0, 1e-14);
  // P(1, 0, 0) = σ(1.3) (1 − σ(−0.4)) (1 − σ(4))
  const auto sig = [](double l) { return 1.0 / (1.0 + std::exp(-l)); };
  EXPECT_NEAR(std::exp(log_p(1)), sig(1.3) * (1 - sig(-0.4)) * (1 - sig(4.0)), 1e-14);
}

TEST(Bernoulli, EntropyAndKlEqualTheirSumsOverAllOutcomes) {
  const VectorD logits_p = (VectorD(3) << 1.3, -0.4, 2.5).finished();
  const VectorD logits_q = (VectorD(3) << -0.7, 0.2, 3.0).finished();
  const MatrixD z = allOutcomes(3);
  RowD log_p(8), log_q(8), h(1), kl(1);
  Bits::logPmf(z, logits_p.replicate(1, 8), log_p);
  Bits::logPmf(z, logits_q.replicate(1, 8), log_q);
  Bits::entropy(logits_p, h);
  Bits::kl(logits_p, logits_q, kl);
  const RowD p = log_p.array().exp();
  EXPECT_NEAR(h(0), -(p.array() * log_p.array()).sum(), 1e-13);
  EXPECT_NEAR(kl(0), (p.array() * (log_p - log_q).array()).sum(), 1e-13);
}

// Hard samples z = 1[z̃ > ½] of the Concrete relaxation, n per column of `logits` (d × 1).
MatrixD hardSamples(const VectorD& logits, int n, double tau, std::mt19937_64& rng) {
  const MatrixD l = logits.replicate(1, n);
  MatrixD noise(logits.size(), n), z_soft(logits.size(), n), z_hard(logits.size(), n);
  Bits::sampleNoise(rng, noise);
  Bits::relaxedSample(l, noise, tau, z_soft, z_hard);
  return z_hard;
}

TEST(Bernoulli, HardConcreteSamplesAreOneWithProbabilitySigmoidOfTheLogitForAnyTemperature) {
  const int n = 100000;
  std::mt19937_64 rng(12);
  const VectorD logits = (VectorD(3) << -2.0, 0.0, 1.5).finished();
  for (double tau : {0.1, 0.5, 2.0}) {
    const MatrixD z = hardSamples(logits, n, tau, rng);
    for (int i = 0; i < 3; ++i) {
      const double p = 1.0 / (1.0 + std::exp(-logits(i)));
      EXPECT_NEAR(z.row(i).mean(), p, kSigmas * std::sqrt(p * (1 - p) / n)) << "tau " << tau << " bit " << i;
    }
  }
}

TEST(Bernoulli, HardSampleIsTheRelaxedSampleThresholdedAtOneHalf) {
  std::mt19937_64 rng(13);
  const MatrixD logits = randomMatrix(4, 500, rng, 2.0);
  MatrixD noise(4, 500), z_soft(4, 500), z_hard(4, 500);
  Bits::sampleNoise(rng, noise);
  Bits::relaxedSample(logits, noise, 0.7, z_soft, z_hard);
  for (Eigen::Index i = 0; i < z_soft.size(); ++i) {
    if (std::abs(z_soft.data()[i] - 0.5) > 1e-12) {
      EXPECT_EQ(z_hard.data()[i], z_soft.data()[i] > 0.5 ? 1.0 : 0.0);
    }
    EXPECT_GT(z_soft.data()[i], 0.0);
    EXPECT_LT(z_soft.data()[i], 1.0);
  }
}

TEST(Bernoulli, EntropyAndKlMatchMonteCarloEstimatesFromHardSamples) {
  const int n = 200000;
  std::mt19937_64 rng(14);
  const VectorD logits_p = (VectorD(3) << 0.8, -1.2, 0.1).finished();
  const VectorD logits_q = (VectorD(3) << -0.5, 0.5, 2.0).finished();
  const MatrixD z = hardSamples(logits_p, n, 0.5, rng);
  RowD log_p(n), log_q(n), h(1), kl(1);
  Bits::logPmf(z, logits_p.replicate(1, n), log_p);
  Bits::logPmf(z, logits_q.replicate(1, n), log_q);
  Bits::entropy(logits_p, h);
  Bits::kl(logits_p, logits_q, kl);
  const Estimate entropy = monteCarlo(-log_p);
  const Estimate divergence = monteCarlo(log_p - log_q);
  EXPECT_NEAR(h(0), entropy.mean, kSigmas * entropy.standard_error);
  EXPECT_NEAR(kl(0), divergence.mean, kSigmas * divergence.standard_error);
  EXPECT_GT(kl(0), 0.5);
}

struct BernoulliCase {
  MatrixD z, logits, logits_q;
  RowD weights;
};

BernoulliCase makeBernoulliCase(std::uint64_t seed, int d = 3, int n = 5) {
  std::mt19937_64 rng(seed);
  BernoulliCase c;
  c.logits = randomMatrix(d, n, rng, 2.0);
  c.logits_q = randomMatrix(d, n, rng, 2.0);
  c.z = (randomMatrix(d, n, rng).array() > 0.0).cast<double>();
  c.weights = randomMatrix(1, n, rng);
  return c;
}

TEST(Bernoulli, LogPmfBackwardMatchesCentralFiniteDifferences) {
  BernoulliCase c = makeBernoulliCase(15);
  MatrixD grad = MatrixD::Zero(c.logits.rows(), c.logits.cols());
  Bits::logPmfBackward(c.z, c.logits, c.weights, grad);
  const auto loss = [&] {
    RowD log_p(c.z.cols());
    Bits::logPmf(c.z, c.logits, log_p);
    return weighted(log_p, c.weights);
  };
  expectClose(grad, centralDifferences(loss, c.logits), "d/dlogits");
}

TEST(Bernoulli, EntropyBackwardMatchesCentralFiniteDifferences) {
  BernoulliCase c = makeBernoulliCase(16);
  MatrixD grad = MatrixD::Zero(c.logits.rows(), c.logits.cols());
  Bits::entropyBackward(c.logits, c.weights, grad);
  const auto loss = [&] {
    RowD h(c.logits.cols());
    Bits::entropy(c.logits, h);
    return weighted(h, c.weights);
  };
  expectClose(grad, centralDifferences(loss, c.logits), "d/dlogits");
}

TEST(Bernoulli, KlBackwardMatchesCentralFiniteDifferences) {
  BernoulliCase c = makeBernoulliCase(17);
  const Eigen::Index d = c.logits.rows(), n = c.logits.cols();
  MatrixD grad_p = MatrixD::Zero(d, n), grad_q = MatrixD::Zero(d, n);
  Bits::klBackward(c.logits, c.logits_q, c.weights, grad_p, grad_q);
  const auto loss = [&] {
    RowD kl(n);
    Bits::kl(c.logits, c.logits_q, kl);
    return weighted(kl, c.weights);
  };
  expectClose(grad_p, centralDifferences(loss, c.logits), "d/dlogits_p");
  expectClose(grad_q, centralDifferences(loss, c.logits_q), "d/dlogits_q");
}

TEST(Bernoulli, ConcreteRelaxationBackwardMatchesCentralFiniteDifferences) {
  BernoulliCase c = makeBernoulliCase(18);
  const Eigen::Index d = c.logits.rows(), n = c.logits.cols();
  std::mt19937_64 rng(180);
  MatrixD noise(d, n);
  Bits::sampleNoise(rng, noise);
  const MatrixD upstream = randomMatrix(d, n, rng);  // ∂L/∂z, applied to z̃ by straight-through
  for (double tau : {0.3, 1.0}) {
    MatrixD z_soft(d, n), z_hard(d, n);
    Bits::relaxedSample(c.logits, noise, tau, z_soft, z_hard);
    MatrixD grad = MatrixD::Zero(d, n);
    Bits::relaxedSampleBackward(z_soft, tau, upstream, grad);
    const auto loss = [&] {
      MatrixD soft(d, n), hard(d, n);
      Bits::relaxedSample(c.logits, noise, tau, soft, hard);
      return (soft.array() * upstream.array()).sum();
    };
    expectClose(grad, centralDifferences(loss, c.logits), tau < 0.5 ? "tau 0.3" : "tau 1");
  }
}

TEST(Bernoulli, SaturatedLogitsGiveFiniteValuesAndGradients) {
  MatrixD logits(2, 2);
  logits << 60.0, -60.0, -800.0, 800.0;
  const MatrixD z = (MatrixD(2, 2) << 1.0, 0.0, 1.0, 0.0).finished();
  RowD log_p(2), h(2), kl(2);
  Bits::logPmf(z, logits, log_p);
  Bits::entropy(logits, h);
  Bits::kl(logits, -logits, kl);
  MatrixD grad = MatrixD::Zero(2, 2);
  Bits::logPmfBackward(z, logits, RowD::Ones(2), grad);
  Bits::entropyBackward(logits, RowD::Ones(2), grad);
  Bits::klBackward(logits, -logits, RowD::Ones(2), grad, grad);
  EXPECT_TRUE(log_p.allFinite() && h.allFinite() && kl.allFinite() && grad.allFinite());
  EXPECT_NEAR(log_p(0), -800.0, 1e-9);  // the unlikely bit: log σ(−800)
  EXPECT_NEAR(h(0), 0.0, 1e-20);
  Eigen::MatrixXf logits_f = logits.cast<float>();
  Eigen::RowVectorXf h_f(2), kl_f(2);
  Bernoulli<float>::entropy(logits_f, h_f);
  Bernoulli<float>::kl(logits_f, -logits_f, kl_f);
  EXPECT_TRUE(h_f.allFinite() && kl_f.allFinite());
  // A clamp keeps logits where the entropy gradient has not vanished (docs/DESIGN.md pitfalls).
  MatrixD clamped(2, 2);
  Clamp<double>::forward(logits, -8.0, 8.0, clamped);
  EXPECT_EQ(clamped.cwiseAbs().maxCoeff(), 8.0);
}

TEST(Bernoulli, FloatMatchesDoubleToFloatTolerance) {
  BernoulliCase c = makeBernoulliCase(19, 3, 6);
  RowD log_p(6), h(6), kl(6);
  Eigen::RowVectorXf log_p_f(6), h_f(6), kl_f(6);
  Bits::logPmf(c.z, c.logits, log_p);
  Bits::entropy(c.logits, h);
  Bits::kl(c.logits, c.logits_q, kl);
  const Eigen::MatrixXf z_f = c.z.cast<float>(), l_f = c.logits.cast<float>(), lq_f = c.logits_q.cast<float>();
  Bernoulli<float>::logPmf(z_f, l_f, log_p_f);
  Bernoulli<float>::entropy(l_f, h_f);
  Bernoulli<float>::kl(l_f, lq_f, kl_f);
  EXPECT_LE((log_p_f.cast<double>() - log_p).cwiseAbs().maxCoeff(), 1e-5 * (1 + log_p.cwiseAbs().maxCoeff()));
  EXPECT_LE((h_f.cast<double>() - h).cwiseAbs().maxCoeff(), 1e-5 * (1 + h.cwiseAbs().maxCoeff()));
  EXPECT_LE((kl_f.cast<double>() - kl).cwiseAbs().maxCoeff(), 1e-5 * (1 + kl.cwiseAbs().maxCoeff()));
}

}  // namespace
}  // namespace skillspace::agent
