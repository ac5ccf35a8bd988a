// Tests of transfer (agent/transfer.h): frozen means frozen; on a new task equal to a pre-training task,
// the NLopt search and the high-level policy reach the frozen policy's own return R_ref (within a stated
// tolerance); checkpoints that do not fit the new task are refused naming why; the sequence task's flag is
// dropped for the frozen policy and seen by the high-level one. One small embedding learner is pre-trained
// once per test binary on the point-mass four-directions task set and saved in a temporary directory.
#include "agent/transfer.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <vector>

#include "agent/checkpoint.h"
#include "agent/learner_checkpoint.h"
#include "dynamics/point_mass.h"
#include "transfer_test_util.h"

namespace skillspace::agent {
namespace {

namespace fs = std::filesystem;
using namespace test;

// The fast tests need a skill policy, not a good one.
constexpr int kPretrainSteps = 3000;


TEST(Transfer, FrozenMeansFrozenTheSkillWeightsAreBitIdenticalAfterARun) {
  const Pretrained& p = pretrained(kPretrainSteps);
  const std::string file_before = readAll(p.embedding);
  const auto before = loadSkillLearner(p.embedding);
  dynamics::PointMass diag(pointMass("diagonal"));
  TransferConfig tc = smallTransfer("embedding", p.embedding);
  TransferRun run(tc, diag, 3);
  const Eigen::VectorXf high_before = run.trainer()->learner().policyNet().params();
  const TransferResult res = run.run();
  EXPECT_EQ(res.curve.size(), 3u);
  EXPECT_GE(res.curve.back().env_steps, 1000);
  EXPECT_EQ(res.curve.front().env_steps, 0);
  // the high-level policy learned, the skill did not
  EXPECT_FALSE((high_before.array() == run.trainer()->learner().policyNet().params().array()).all());
  const SkillLearner& after = *run.pretrained();
  EXPECT_TRUE((before->policyNet().params().array() == after.policyNet().params().array()).all());
  EXPECT_TRUE((before->embeddingNet().params().array() == after.embeddingNet().params().array()).all());
  EXPECT_TRUE((before->inferenceNet().params().array() == after.inferenceNet().params().array()).all());
  EXPECT_EQ(readAll(p.embedding), file_before);
  // the policy the environment actually acts with is the checkpoint's
  Rng rng(1);
  (void)run.traceEpisode(rng);
  TransferEnvironment probe(diag, FrozenSkill(*before), makeObservationMap({}, 4, 4), transferBox(*before, 3.0), 1);
  EXPECT_TRUE((probe.skill().params().array() == before->policyNet().params().array()).all());
}

TEST(Transfer, ACheckpointThatDoesNotFitTheNewTaskIsRefusedNamingWhy) {
  const Pretrained& p = pretrained(kPretrainSteps);
  dynamics::PointMass four(pointMass("four-directions"));
  OneTask short_obs(four, 0, 3);  // observation size 3 < the checkpoint's 4
  auto message = [&](const TransferConfig& tc, const dynamics::Environment& env) -> std::string {
    try {
      TransferRun run(tc, env, 1);
    } catch (const std::exception& e) {
      return e.what();
    }
    return "(accepted)";
  };
  const std::string obs = message(smallTransfer("embedding", p.embedding), short_obs);
  EXPECT_NE(obs.find("observation size 3"), std::string::npos) << obs;
  EXPECT_NE(obs.find("checkpoint's observation size 4"), std::string::npos) << obs;
  const std::string variant = message(smallTransfer("no-kl", p.embedding), OneTask(four, 0));
  EXPECT_NE(variant.find("variant no-kl"), std::string::npos) << variant;
  EXPECT_NE(variant.find("has variant embedding"), std::string::npos) << variant;
  TransferConfig bad_map = smallTransfer("embedding", p.embedding);
  bad_map.skill_observation = {0, 1, 2};
  const std::string map = message(bad_map, OneTask(four, 0));
  EXPECT_NE(map.find("skill_observation has 3 entries"), std::string::npos) << map;
  // a corrupt checkpoint: refused by the container
  const fs::path bad = p.dir / "flipped.bin";
  std::string image = readAll(p.embedding);
  image[image.size() / 2] ^= 1;
  std::ofstream(bad, std::ios::binary) << image;
  EXPECT_THROW(TransferRun(smallTransfer("embedding", bad), OneTask(four, 0), 1), CheckpointError);
}

TEST(Transfer, TheSequenceFlagIsDroppedForTheFrozenPolicyAndSeenByTheHighLevelOne) {
  const Pretrained& p = pretrained(kPretrainSteps);
  dynamics::PointMass seq(pointMass("sequence"));
  ASSERT_EQ(seq.spec().observation_size, 5);
  TransferConfig tc = smallTransfer("embedding", p.embedding);
  tc.hold_steps = 3;
  TransferRun run(tc, seq, 2);
  EXPECT_EQ(run.trainer()->learner().observationSize(), 5);  // f(z|x) sees the flag
  EXPECT_EQ(run.pretrained()->observationSize(), 4);         // π_θ does not
  EXPECT_EQ(run.trainer()->learner().actionSize(), 3);       // the action is z
  EXPECT_DOUBLE_EQ(run.trainer()->config().retrace.gamma, std::pow(0.99, 3));
  const ObservationMap m = makeObservationMap({}, 5, 4);
  EXPECT_EQ(m.indices, (std::vector<int>{0, 1, 2, 3}));
  Eigen::VectorXd x(5);
  x << 1, 2, 3, 4, 1;
  EXPECT_EQ(m.apply(x), Eigen::Vector4d(1, 2, 3, 4));
  // an explicit map is checked
  EXPECT_THROW(makeObservationMap({0, 1, 2, 9}, 5, 4), std::invalid_argument);
  Rng rng(4);
  const TransferTrace tr = run.traceEpisode(rng);
  EXPECT_EQ(tr.observations.rows(), 5);
  EXPECT_EQ(tr.z.rows(), 3);
  EXPECT_EQ(tr.z.cols(), 30);  // one column per LOW-level step
  for (int j = 0; j + 2 < 30; j += 3) {  // z held for 3 steps
    EXPECT_EQ(tr.z.col(j), tr.z.col(j + 1));
    EXPECT_EQ(tr.z.col(j), tr.z.col(j + 2));
  }
  for (int j = 0; j < tr.observations.cols(); ++j)
    EXPECT_TRUE(tr.observations(4, j) == 0.0 || tr.observations(4, j) == 1.0);
}

TEST(Transfer, TaskIdAndFlatMethodsRun) {
  const Pretrained& p = pretrained(kPretrainSteps);
  dynamics::PointMass diag(pointMass("diagonal"));
  const auto before = loadSkillLearner(p.task_id);
  TransferRun tid(smallTransfer("task-id", p.task_id), diag, 1);
  EXPECT_EQ(tid.trainer()->learner().actionSize(), 4);  // a continuous task vector in [0, 1]^4
  EXPECT_EQ(tid.box().lower, Eigen::VectorXd::Zero(4));
  EXPECT_EQ(tid.box().upper, Eigen::VectorXd::Ones(4));
  const TransferResult r = tid.run();
  EXPECT_EQ(r.curve.size(), 3u);
  EXPECT_TRUE((before->policyNet().params().array() == tid.pretrained()->policyNet().params().array()).all());
  TransferConfig fc = smallTransfer("flat", "");
  TransferRun flat(fc, diag, 1);
  EXPECT_EQ(flat.pretrained(), nullptr);
  EXPECT_EQ(flat.trainer()->learner().actionSize(), 2);
  const TransferResult f = flat.run();
  EXPECT_EQ(f.curve.back().env_steps, flat.trainer()->envSteps());
  EXPECT_GE(f.curve.back().env_steps, 1000);
}

// transfer.learner.trainer's warm-up and replay ratio count LOW-level steps whatever hold_steps is: the
// high-level learner makes the updates a flat learner makes on the same low-level budget. Unscaled, a
// 200-step warm-up with z held 10 steps waited 200 decisions = 2,000 low-level steps, the whole budget.
TEST(Transfer, TheWarmUpAndTheReplayRatioCountLowLevelStepsWhenZIsHeld) {
  const Pretrained& p = pretrained(kPretrainSteps);
  dynamics::PointMass diag(pointMass("diagonal"));
  TransferConfig tc = smallTransfer("embedding", p.embedding);  // warm-up 200, ratio 0.5, 1,000 steps
  tc.hold_steps = 10;
  TransferRun run(tc, diag, 5);
  EXPECT_EQ(run.trainer()->config().trainer.warmup_steps, 20);       // decisions: 200 low-level steps
  EXPECT_DOUBLE_EQ(run.trainer()->config().trainer.replay_ratio, 5.0);  // per decision: 0.5 per low-level step
  EXPECT_DOUBLE_EQ(run.config().learner.trainer.replay_ratio, 0.5);   // the config as given
  run.run();
  const std::int64_t decisions = run.trainer()->envSteps();
  EXPECT_GE(decisions * 10, 1000);
  EXPECT_EQ(run.trainer()->learner().updates() + run.trainer()->learner().skippedUpdates(),
            static_cast<std::int64_t>(std::floor(5.0 * static_cast<double>(decisions - 20))));
  EXPECT_GE(run.trainer()->learner().updates(), 390);  // ≈ 0.5 × (1,000 − 200)
  // hold_steps = 1 and flat are unchanged
  tc.hold_steps = 1;
  TransferRun one(tc, diag, 5);
  EXPECT_EQ(one.trainer()->config().trainer.warmup_steps, 200);
  EXPECT_DOUBLE_EQ(one.trainer()->config().trainer.replay_ratio, 0.5);
  tc.method = TransferMethod::kFlat;
  tc.hold_steps = 10;
  TransferRun flat(tc, diag, 5);
  EXPECT_EQ(flat.trainer()->config().trainer.warmup_steps, 200);
  EXPECT_DOUBLE_EQ(flat.trainer()->config().trainer.replay_ratio, 0.5);
}

// The high-level learner acts in [-1, 1]^d; the environment maps u to z in the box (and clips beyond it).
TEST(Transfer, TheHighLevelActionIsTheBoxNormalizedToPlusMinusOne) {
  const Pretrained& p = pretrained(kPretrainSteps);
  const auto l = loadSkillLearner(p.embedding);
  dynamics::PointMass diag(pointMass("diagonal"));
  const EmbeddingBox box = transferBox(*l, 3.0);
  TransferEnvironment env(diag, FrozenSkill(*l), makeObservationMap({}, 4, 4), box, 1);
  const int d = static_cast<int>(box.lower.size());
  EXPECT_EQ(env.spec().action_low, Eigen::VectorXd::Constant(d, -1.0));
  EXPECT_EQ(env.spec().action_high, Eigen::VectorXd::Constant(d, 1.0));
  EXPECT_TRUE(env.latentFromAction(Eigen::VectorXd::Constant(d, -1.0)).isApprox(box.lower));
  EXPECT_TRUE(env.latentFromAction(Eigen::VectorXd::Constant(d, 1.0)).isApprox(box.upper));
  EXPECT_TRUE(env.latentFromAction(Eigen::VectorXd::Constant(d, 7.0)).isApprox(box.upper));  // clipped
  const Eigen::VectorXd z = 0.25 * box.lower + 0.75 * box.upper;
  EXPECT_TRUE(env.latentFromAction(env.actionFromLatent(z)).isApprox(z));
  EXPECT_NEAR(env.actionFromLatent(z)[0], 0.5, 1e-12);
  // the z the frozen policy acts with is the mapped one, and a clipped action is counted
  Rng rng(4);
  env.setRecording(true);
  env.reset(0, rng);
  env.step(Eigen::VectorXd::Constant(d, 0.5));
  env.step(Eigen::VectorXd::Constant(d, 3.0));
  EXPECT_TRUE(env.trace().z.col(0).isApprox(env.latentFromAction(Eigen::VectorXd::Constant(d, 0.5))));
  EXPECT_TRUE(env.trace().z.col(1).isApprox(box.upper));
  EXPECT_EQ(env.counters().clipped_steps, 1);
}

// A TransferRun run in chunks, checkpointed (through the file image) and restored into a new run between
// them, learns exactly as one straight run: the same curve bit for bit, the same high-level weights, the
// same trace. The chunk ends fall between evaluations (and, with z held 3 steps, need the low-level step
// counter restored); an embedding transfer and a flat one (whose steps are the Trainer's own).
TEST(Transfer, ARunInChunksSavedAndRestoredBetweenThemGivesTheStraightRunsCurveBitForBit) {
  const Pretrained& p = pretrained(kPretrainSteps);
  dynamics::PointMass diag(pointMass("diagonal"));
  for (const char* method : {"embedding", "flat"}) {
    SCOPED_TRACE(method);
    TransferConfig tc = smallTransfer(method, std::string(method) == "flat" ? "" : p.embedding.string());
    tc.hold_steps = std::string(method) == "flat" ? 1 : 3;
    tc.eval_period = 300;  // evaluations at 0, 300, 600, 900, 1000
    TransferRun straight(tc, diag, 7);
    std::vector<TransferCurvePoint> straight_points;
    const TransferResult want = straight.run([&](const TransferCurvePoint& q) { straight_points.push_back(q); });
    ASSERT_EQ(want.curve.size(), 5u);
    EXPECT_EQ(straight_points.size(), want.curve.size());

    std::vector<TransferCurvePoint> seen;  // every chunk's new points, restored ones not repeated
    auto record = [&](const TransferCurvePoint& q) { seen.push_back(q); };
    std::unique_ptr<TransferRun> run = std::make_unique<TransferRun>(tc, diag, 7);
    std::int64_t restored_steps = -1;
    for (std::int64_t until = 450;; until += 250) {  // chunks end at 450, 700, 950 (mid-interval)
      if (run->runUntil(until, record)) break;
      EXPECT_GE(run->lowLevelSteps(), until);
      EXPECT_FALSE(run->finished());
      const Checkpoint ck = Checkpoint::parse(run->checkpoint().serialize());
      const auto points = run->result().curve.size();
      run = std::make_unique<TransferRun>(tc, diag, 7);  // a new process: built from the config and seed
      run->restore(ck);
      EXPECT_EQ(run->result().curve.size(), points);
      restored_steps = run->lowLevelSteps();
      EXPECT_GE(restored_steps, until);
    }
    EXPECT_GE(restored_steps, 950);
    EXPECT_TRUE(run->finished());
    const TransferResult& got = run->result();
    ASSERT_EQ(got.curve.size(), want.curve.size());
    ASSERT_EQ(seen.size(), want.curve.size());
    for (std::size_t i = 0; i < want.curve.size(); ++i) {
      EXPECT_EQ(got.curve[i].env_steps, want.curve[i].env_steps) << i;
      EXPECT_EQ(got.curve[i].return_mean, want.curve[i].return_mean) << i;  // bit for bit
      EXPECT_EQ(seen[i].env_steps, want.curve[i].env_steps) << i;
      EXPECT_EQ(seen[i].return_mean, want.curve[i].return_mean) << i;
    }
    EXPECT_EQ(got.final_return, want.final_return);
    EXPECT_EQ(run->lowLevelSteps(), straight.lowLevelSteps());
    EXPECT_EQ(run->trainer()->envSteps(), straight.trainer()->envSteps());
    EXPECT_TRUE((run->trainer()->learner().policyNet().params().array() ==
                 straight.trainer()->learner().policyNet().params().array()).all());
    Rng a(11), b(11);
    const TransferTrace ta = straight.traceEpisode(a), tb = run->traceEpisode(b);
    auto same = [](const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
      return x.rows() == y.rows() && x.cols() == y.cols() && (x.array() == y.array()).all();
    };
    EXPECT_TRUE(same(ta.rewards, tb.rewards));
    EXPECT_TRUE(same(ta.z, tb.z));
    // a checkpoint of another method is refused
    if (std::string(method) == "embedding") {
      TransferRun fresh(tc, diag, 7);
      fresh.runUntil(100);
      Checkpoint ck = fresh.checkpoint();
      ck.putString("transfer/method", "no-kl");
      TransferRun other(tc, diag, 7);
      EXPECT_THROW(other.restore(ck), CheckpointError);
    }
  }
  // nlopt-search has no checkpoint of its own
  TransferRun search(smallTransfer("nlopt-search", p.embedding), diag, 7);
  EXPECT_FALSE(search.checkpointable());
  EXPECT_THROW(search.checkpoint(), std::logic_error);
}

// A Bernoulli embedding transfers the same way: the box is [0, 1]^d and the frozen policy stays frozen.
TEST(Transfer, ABernoulliEmbeddingTransfersOverTheUnitBox) {
  const fs::path dir = fs::temp_directory_path() / ("skillspace_transfer_bernoulli_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  dynamics::PointMass four(pointMass("four-directions"));
  LearnerConfig c = pretrainConfig("embedding");
  c.embedding.family = Family::kBernoulli;
  Trainer t(four.spec(), c, 3);
  t.train(four, 1500);
  saveTrainerCheckpoint(t, dir / "bernoulli.bin", false);
  const auto before = loadSkillLearner(dir / "bernoulli.bin");
  dynamics::PointMass diag(pointMass("diagonal"));
  TransferRun run(smallTransfer("embedding", dir / "bernoulli.bin"), diag, 2);
  const int d = before->zSize();
  EXPECT_EQ(run.box().lower, Eigen::VectorXd::Zero(d));
  EXPECT_EQ(run.box().upper, Eigen::VectorXd::Ones(d));
  const TransferResult res = run.run();
  EXPECT_EQ(res.curve.size(), 3u);
  EXPECT_TRUE((before->policyNet().params().array() == run.pretrained()->policyNet().params().array()).all());
  Rng rng(5);
  const TransferTrace tr = run.traceEpisode(rng);
  ASSERT_EQ(tr.z.rows(), d);
  ASSERT_GT(tr.z.cols(), 0);
  EXPECT_GE(tr.z.minCoeff(), 0.0);
  EXPECT_LE(tr.z.maxCoeff(), 1.0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace skillspace::agent
