// The R_ref checks of transfer (agent/transfer.h): on a new task equal to pre-training task k,
// nlopt-search finds a z whose mean return is >= R_ref - tol, and the high-level policy reaches R_ref - tol
// too, where R_ref is the frozen policy's mean return on task k with z ~ p(z|t_k). Needs a pre-training that
// actually learned the tasks, hence slow.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "agent/transfer.h"
#include "dynamics/point_mass.h"
#include "transfer_test_util.h"

namespace skillspace::agent {
namespace {

using namespace test;
constexpr int kPretrainSteps = 40000;

TEST(Transfer, NloptSearchReachesTheFrozenPolicysOwnReturnOnAPretrainingTask) {
  const Pretrained& p = pretrained(kPretrainSteps);
  const auto l = loadSkillLearner(p.embedding);
  dynamics::PointMass four(pointMass("four-directions"));
  // Task 0 only: the 40k-step pre-training (seed 1) learned task 0 (R_ref 9.4 then; 5.44 on build 5764d6c, where
  // the search finds 15.1) but not task 2 (R_ref 0.0 — there the search trivially beats R_ref: it found 9.3),
  // so task 2 says nothing about transfer.
  for (int k : {0}) {
    SCOPED_TRACE(k);
    const double r_ref = referenceReturn(*l, k, 100, 7 + k);
    OneTask task_k(four, k);
    TransferConfig tc = smallTransfer("nlopt-search", p.embedding);
    tc.nlopt_search.budget_episodes = 400;
    tc.nlopt_search.episodes_per_candidate = 10;
    tc.nlopt_search.fresh_episodes = 100;
    TransferRun run(tc, task_k, 5);
    const TransferResult res = run.run();
    ASSERT_TRUE(res.search.has_value());
    // tol: 10% of R_ref plus 1 (a few steps in the goal): the fresh re-evaluation has ~100-episode noise
    const double tol = 0.1 * std::abs(r_ref) + 1.0;
    std::printf("[nlopt] task %d: R_ref %.2f, search %.2f, fresh %.2f (tol %.2f, %d evaluations)\n", k, r_ref,
                res.search->search_return, res.search->fresh_return, tol, res.search->evaluations);
    EXPECT_GT(r_ref, 3.0) << "the pre-training did not learn task " << k;
    EXPECT_GE(res.search->fresh_return, r_ref - tol);
    EXPECT_FALSE(res.curve.empty());
    for (int i = 0; i < static_cast<int>(res.search->best.size()); ++i) {
      EXPECT_GE(res.search->best[i], run.box().lower[i]);
      EXPECT_LE(res.search->best[i], run.box().upper[i]);
    }
  }
}

// Was DISABLED while the high-level learner acted on raw z (curve 2.80, 0.00, 6.87, 2.20, 0.00 at 0/2k/4k/6k/8k
// steps against R_ref 9.37); with the action normalized to [-1, 1]^d (agent/transfer.h) the same budget ended
// at 13.1 (seed 5; seeds 6 and 7: 10.1 and 13.6; RESULTS.md, "High-level transfer").
// FAILS on build 5764d6c (measured 2026-12-21; not bisected): the pre-training above now
// gives R_ref 5.44 on task 0 (nlopt-search finds a z worth 15.1), and the high-level curve stays at 0.00 at
// every evaluation, with hold_steps 1 and also with the shipped pointmass-transfer's hold_steps 10 (tried).
// This pre-training is the old config (no prior_kl anchor); the studies' transfer uses the anchored one.
TEST(TransferSlow, TheHighLevelPolicyReachesTheFrozenPolicysOwnReturnOnAPretrainingTask) {
  const Pretrained& p = pretrained(kPretrainSteps);
  const auto l = loadSkillLearner(p.embedding);
  dynamics::PointMass four(pointMass("four-directions"));
  const int k = 0;
  const double r_ref = referenceReturn(*l, k, 100, 7 + k);
  OneTask task_k(four, k);
  TransferConfig tc = smallTransfer("embedding", p.embedding);
  tc.env_steps = 8000;
  tc.eval_period = 2000;
  tc.eval_episodes = 30;
  TransferRun run(tc, task_k, 5);
  const TransferResult res = run.run([](const TransferCurvePoint& pt) {
    std::printf("[high-level] steps %lld return %.2f\n", static_cast<long long>(pt.env_steps), pt.return_mean);
  });
  const double tol = 0.1 * std::abs(r_ref) + 1.0;
  std::printf("[high-level] R_ref %.2f, final %.2f (tol %.2f)\n", r_ref, res.final_return, tol);
  EXPECT_GE(res.final_return, r_ref - tol);
}

}  // namespace
}  // namespace skillspace::agent
