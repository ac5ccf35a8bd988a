// The R_ref checks of transfer (agent/transfer.h): on a new task equal to pre-training task k,
// nlopt-search finds a z whose mean return is >= R_ref - tol, and the high-level policy reaches R_ref - tol
// too, where R_ref is the frozen policy's mean return on task k with z ~ p(z|t_k). Needs a pre-training that
// actually learned the tasks, hence slow: the small one of transfer_test_util.h for nlopt-search, the shipped
// pointmass-transfer pre-training for the high-level learner.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "agent/transfer.h"
#include "dynamics/point_mass.h"
#include "experiments/pointmass_transfer.h"
#include "shipped_config_util.h"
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

// The high-level learner with the shipped pointmass-transfer config (experiments/configs/pointmass-transfer.toml):
// its four-directions pre-training ([pretrain], pretrain_steps) and its transfer ([transfer]: hold_steps 10,
// env_steps 10,000), on a new task equal to the pre-training task the frozen policy solves best. This is the
// transfer the study runs; the check is that it recovers what the embedding already holds.
//
// On build 2d2a82c (100 s): R_ref 38.02, 37.45, 37.32, 37.66 on tasks 0-3; the high-level curve on task 0 goes 0.00,
// 21.5, 32.1, 35.7, 36.0, 36.7 over the 10,000 steps, against R_ref - tol = 33.2. With the high-level action
// ignored (z held at the box's centre, tried) it fails.
//
// History: this test used the small pre-training above (no prior_kl anchor, horizon 30) and its task 0, and
// failed from build 5764d6c on (high-level curve 0.00 throughout, with hold_steps 1 and 10). Measured 2026-12-21
// with a driver beside this test (not kept): that pre-training learned task 0 poorly (R_ref 5.44, embedding
// σ ≈ 0.02-0.08 in a box about 5 wide) and tasks 2 and 3 not at all; on its task 1 (R_ref 8.99) the same
// high-level config ended at 16.37 with hold_steps 1 (0.00 with hold_steps 10). So the failure was the
// pre-training's, not the high-level learner's.
TEST(TransferSlow, TheHighLevelPolicyReachesTheFrozenPolicysOwnReturnOnAPretrainingTask) {
  const auto c = skillspace::test::shippedConfig<experiments::PointMassTransferConfig>("pointmass-transfer");
  dynamics::PointMassConfig env_config = c.env;
  env_config.task_set = "four-directions";
  dynamics::PointMass four(env_config);
  LearnerConfig lc = c.pretrain;
  lc.variant = Variant::kEmbedding;
  Trainer pre(four.spec(), lc, 1);
  pre.train(four, c.pretrain_steps);
  const SkillLearner& l = pre.learner();

  // R_ref per task: the frozen policy's mean return with z ~ p(z|t_k) and sampled actions, 100 episodes
  int k = 0;
  std::vector<double> r_ref(four.spec().task_count);
  for (int t = 0; t < four.spec().task_count; ++t) {
    Actor actor(l);
    Rng rng(7 + t);
    double sum = 0;
    for (int e = 0; e < 100; ++e) sum += actor.runEpisode(four, t, rng).episode_return;
    r_ref[t] = sum / 100;
    std::printf("[pre-training] task %d: R_ref %.2f\n", t, r_ref[t]);
    if (r_ref[t] > r_ref[k]) k = t;
  }
  ASSERT_GT(r_ref[k], 10.0) << "the pre-training learned no task well enough to transfer from";

  OneTask task_k(four, k);
  TransferConfig tc = c.transfer;
  tc.method = TransferMethod::kEmbedding;
  tc.eval_episodes = 30;  // the final evaluation is the check: 30 episodes instead of the study's 5
  TransferRun run(tc, task_k, l, 5);
  const TransferResult res = run.run([](const TransferCurvePoint& pt) {
    std::printf("[high-level] steps %lld return %.2f\n", static_cast<long long>(pt.env_steps), pt.return_mean);
  });
  const double tol = 0.1 * std::abs(r_ref[k]) + 1.0;
  std::printf("[high-level] task %d: R_ref %.2f, final %.2f (tol %.2f)\n", k, r_ref[k], res.final_return, tol);
  EXPECT_GE(res.final_return, r_ref[k] - tol);
}

}  // namespace
}  // namespace skillspace::agent
