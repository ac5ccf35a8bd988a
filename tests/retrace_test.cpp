// Tests of agent/retrace.h: the backward recursion vs one-step targets, n-step returns and the direct sum
// of eq. 7 (as settled in docs/DESIGN.md); traces c_k; RetraceConfig validation.
#include "agent/retrace.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>
#include <string>

#include "agent/replay_buffer.h"

namespace skillspace::agent {
namespace {

struct Inputs {
  int B, N;
  Eigen::VectorXf r_hat, q_target, v_next, c, valid, terminal;
  Inputs(int b, int n, std::uint64_t seed) : B(b), N(n) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<float> u(-1.0f, 1.0f), u01(0.05f, 1.0f);
    const int BN = B * N;
    r_hat.resize(BN), q_target.resize(BN), v_next.resize(BN), c.resize(BN);
    for (int i = 0; i < BN; ++i) {
      r_hat(i) = u(rng);
      q_target(i) = 3.0f * u(rng);
      v_next(i) = 3.0f * u(rng);
      c(i) = u01(rng);
    }
    valid = Eigen::VectorXf::Ones(BN);
    terminal = Eigen::VectorXf::Zero(BN);
  }
  Eigen::VectorXf run(double gamma) const {
    Eigen::VectorXf q_ret(B * N);
    calcRetraceTargets(B, N, gamma, r_hat, q_target, v_next, c, valid, terminal, q_ret);
    return q_ret;
  }
};

TEST(Retrace, EqualsOneStepTargetWhenTracesAreZero) {
  Inputs in(3, 6, 1);
  in.c.setZero();
  const double gamma = 0.9;
  const Eigen::VectorXf q_ret = in.run(gamma);
  for (int i = 0; i < in.B * in.N; ++i) {
    EXPECT_NEAR(q_ret(i), in.r_hat(i) + gamma * in.v_next(i), 1e-5) << "entry " << i;
  }
}

TEST(Retrace, EqualsNStepReturnWhenTracesAreOneAndQIsActionIndependent) {
  // Q'(s_j, a) = v_j for every a, so V'_{j+1} = v_{j+1} and every correction r̂ + γ V' − Q' telescopes.
  const int B = 2, N = 7;
  Inputs in(B, N, 2);
  in.c.setOnes();
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<float> u(-5.0f, 5.0f);
  Eigen::MatrixXf v(N + 1, B);  // v(j, b): value of state j of sequence b
  for (int b = 0; b < B; ++b)
    for (int j = 0; j <= N; ++j) v(j, b) = u(rng);
  for (int b = 0; b < B; ++b)
    for (int j = 0; j < N; ++j) {
      in.q_target(b * N + j) = v(j, b);
      in.v_next(b * N + j) = v(j + 1, b);
    }
  const double gamma = 0.95;
  const Eigen::VectorXf q_ret = in.run(gamma);
  for (int b = 0; b < B; ++b)
    for (int i = 0; i < N; ++i) {
      // Σ_{j=i}^{N-1} γ^{j-i} r̂_j + γ^{N-i} V'(s_N)
      double n_step = 0.0;
      for (int j = i; j < N; ++j) n_step += std::pow(gamma, j - i) * in.r_hat(b * N + j);
      n_step += std::pow(gamma, N - i) * v(N, b);
      EXPECT_NEAR(q_ret(b * N + i), n_step, 1e-4) << "sequence " << b << " step " << i;
    }
}

// Direct evaluation of
//   Q_ret(s_i,a_i) = Q'(s_i,a_i) + Σ_{j≥i} γ^{j−i} (Π_{k=i+1..j} c_k) [r̂_j + γ V'_{j+1} − Q'(s_j,a_j)]
// over the valid steps of one sequence, with V' = 0 after a terminal.
double directSum(const Inputs& in, int b, int i, double gamma) {
  const int base = b * in.N;
  double sum = in.q_target(base + i);
  double weight = 1.0;  // γ^{j−i} Π c_k
  for (int j = i; j < in.N && in.valid(base + j) != 0.0f; ++j) {
    if (j > i) weight *= gamma * in.c(base + j);
    const double v_next = in.terminal(base + j) != 0.0f ? 0.0 : in.v_next(base + j);
    sum += weight * (in.r_hat(base + j) + gamma * v_next - in.q_target(base + j));
  }
  return sum;
}

TEST(Retrace, BackwardRecursionEqualsDirectSumOnTerminalAndTruncatedSequences) {
  // sequence 0: 3 steps, then a true terminal; sequence 1: 4 steps, then a time-limit truncation
  // (v_next at its last step is V' of the stored final observation); sequence 2: full, cut by N.
  const int B = 3, N = 5;
  Inputs in(B, N, 4);
  for (int j = 3; j < N; ++j) in.valid(0 * N + j) = 0.0f;
  in.terminal(0 * N + 2) = 1.0f;
  in.valid(1 * N + 4) = 0.0f;
  const double gamma = 0.8;
  const Eigen::VectorXf q_ret = in.run(gamma);
  for (int b = 0; b < B; ++b)
    for (int i = 0; i < N; ++i) {
      if (in.valid(b * N + i) == 0.0f) {
        EXPECT_EQ(q_ret(b * N + i), 0.0f);
        continue;
      }
      EXPECT_NEAR(q_ret(b * N + i), directSum(in, b, i, gamma), 1e-5) << "sequence " << b << " step " << i;
    }
  // At the terminal the target is r̂ alone, whatever v_next holds there.
  EXPECT_NEAR(q_ret(2), in.r_hat(2), 1e-6);
  // A truncation bootstraps: the last step of sequence 1 is r̂ + γ V'(s_T).
  EXPECT_NEAR(q_ret(1 * N + 3), in.r_hat(1 * N + 3) + gamma * in.v_next(1 * N + 3), 1e-5);
}

TEST(Retrace, IgnoresTraceAtSequenceStartAndPaddingValues) {
  Inputs in(2, 4, 5);
  in.valid(1 * 4 + 3) = 0.0f;
  const Eigen::VectorXf before = in.run(0.99);
  in.c(0) = 0.123f;          // c at a sequence's first step is not used
  in.c(1 * 4) = 0.456f;
  in.r_hat(1 * 4 + 3) = 1e6f;  // padding
  in.c(1 * 4 + 3) = 1.0f;
  in.q_target(1 * 4 + 3) = -1e6f;
  const Eigen::VectorXf after = in.run(0.99);
  EXPECT_EQ(before, after);
}

TEST(Retrace, TakesMasksFromASampledBatch) {
  ReplayBuffer replay(1, 1, 1, 100);
  Episode ep;
  ep.observations = Eigen::MatrixXf::Zero(1, 2);
  ep.actions = Eigen::MatrixXf::Zero(1, 2);
  ep.rewards = Eigen::VectorXf::Ones(2);
  ep.log_b_u = Eigen::VectorXf::Zero(2);
  ep.z = Eigen::MatrixXf::Zero(1, 1);
  ep.log_b_z = Eigen::VectorXf::Zero(1);
  ep.final_observation = Eigen::VectorXf::Zero(1);
  ep.end = EpisodeEnd::kTerminal;
  replay.add(std::move(ep));
  Rng rng(7);
  ReplayBatch batch;
  replay.sample(4, 3, 0, rng, batch);
  const Eigen::VectorXf ones = Eigen::VectorXf::Ones(batch.columns());
  Eigen::VectorXf q_ret(batch.columns());
  calcRetraceTargets(batch, 0.5, batch.r, ones * 10.0f, ones * 10.0f, ones, q_ret);
  for (int b = 0; b < 4; ++b) {
    // the last step is terminal: r̂ = 1; a step before it: 1 + 0.5 (10 + 1 (1 − 10)) = 1.5
    const int len = batch.length(b);
    EXPECT_FLOAT_EQ(q_ret(b * 3 + len - 1), 1.0f);
    if (len == 2) {
      EXPECT_FLOAT_EQ(q_ret(b * 3), 1.5f);
    }
    EXPECT_EQ(q_ret(b * 3 + 2), 0.0f);
  }
}

TEST(Retrace, TracesAreTruncatedImportanceWeights) {
  Eigen::VectorXf log_pi(4), log_b(4), log_p_z(4), log_b_z(4), c(4);
  log_pi << -1.0f, -2.0f, 1000.0f, -3.0f;
  log_b << -2.0f, -1.0f, 0.0f, -3.0f;
  log_p_z << 0.0f, 0.0f, 0.0f, -0.5f;
  log_b_z << 0.0f, 0.0f, 0.0f, 0.0f;
  calcTraces(log_pi, log_b, log_p_z, log_b_z, false, c);
  EXPECT_FLOAT_EQ(c(0), 1.0f);               // π > b
  EXPECT_FLOAT_EQ(c(1), std::exp(-1.0f));    // π/b = e^{-1}
  EXPECT_FLOAT_EQ(c(2), 1.0f);               // a huge ratio does not overflow
  EXPECT_FLOAT_EQ(c(3), 1.0f);
  calcTraces(log_pi, log_b, log_p_z, log_b_z, true, c);
  EXPECT_FLOAT_EQ(c(3), std::exp(-0.5f));    // p(z|t)/b(z|t) = e^{-0.5} with z_ratio
  log_pi(0) = std::numeric_limits<float>::quiet_NaN();
  calcTraces(log_pi, log_b, log_p_z, log_b_z, false, c);
  EXPECT_TRUE(std::isnan(c(0)));             // NaN is not hidden as a trace of 1
}

TEST(RetraceConfig, DefaultsAreValidAndBadValuesNameTheKey) {
  EXPECT_NO_THROW(RetraceConfig{}.validate());
  auto message = [](RetraceConfig config) {
    try {
      config.validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  RetraceConfig bad;
  bad.sequence_length = 0;
  EXPECT_NE(message(bad).find("retrace.sequence_length must be in [1, 1000], got 0"), std::string::npos)
      << message(bad);
  bad = RetraceConfig{};
  bad.action_samples = 0;
  EXPECT_NE(message(bad).find("retrace.action_samples"), std::string::npos);
  bad = RetraceConfig{};
  bad.gamma = 1.5;
  EXPECT_NE(message(bad).find("retrace.gamma"), std::string::npos);
  bad.gamma = std::nan("");
  EXPECT_NE(message(bad).find("retrace.gamma"), std::string::npos);
}

TEST(RetraceConfig, VisitsEveryKey) {
  struct Keys {
    std::set<std::string> keys;
    void field(const char* k, int&, int, int) { keys.insert(k); }
    void field(const char* k, double&, double, double) { keys.insert(k); }
    void field(const char* k, bool&) { keys.insert(k); }
  } keys;
  RetraceConfig config;
  config.visit(keys);
  EXPECT_EQ(keys.keys, (std::set<std::string>{"sequence_length", "action_samples", "z_ratio", "gamma"}));
}

}  // namespace
}  // namespace skillspace::agent
