// Tests of the trainer (agent/trainer.h): the deterministic mode reproduces itself bit for bit, the threaded
// mode runs (and holds the replay ratio; TSan: `bash scripts/sanitize.sh thread`), and the embedding variant
// separates the two tasks of the point-mass two-goal toy.
#include "agent/trainer.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <memory>
#include <string>

#include "dynamics/point_mass.h"

namespace skillspace::agent {
namespace {

LearnerConfig smallConfig() {
  LearnerConfig c;
  c.policy.hidden = {32, 32};
  c.critic.hidden = {64, 64};
  c.inference.hidden = {32, 32};
  c.policy.learning_rate = c.critic.learning_rate = c.inference.learning_rate = 1e-3;
  c.embedding.learning_rate = 1e-3;
  c.batch_size = 16;
  c.retrace.sequence_length = 4;
  c.trainer.warmup_steps = 200;
  c.trainer.replay_ratio = 0.25;
  c.trainer.metrics_period = 20;
  return c;
}

dynamics::PointMassConfig twoGoal() {
  dynamics::PointMassConfig p;
  p.task_set = "two-goal";
  p.horizon = 30;
  return p;
}

TEST(Trainer, DeterministicModeReproducesItselfBitForBit) {
  dynamics::PointMass env(twoGoal());
  const LearnerConfig c = smallConfig();
  std::vector<std::vector<TrainMetrics>> runs(2);
  std::vector<Eigen::VectorXf> policy(2), critic(2), embedding(2), inference(2);
  for (int r = 0; r < 2; ++r) {
    Trainer t(env.spec(), c, 42);
    t.train(env, 1500, [&](const TrainMetrics& m) { runs[r].push_back(m); });
    policy[r] = t.learner().policyNet().params();
    critic[r] = t.learner().criticNet().params();
    embedding[r] = t.learner().embeddingNet().params();
    inference[r] = t.learner().inferenceNet().params();
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  ASSERT_GT(runs[0].size(), 2u);
  for (std::size_t i = 0; i < runs[0].size(); ++i) {
    const TrainMetrics &a = runs[0][i], &b = runs[1][i];
    EXPECT_EQ(a.updates, b.updates);
    EXPECT_EQ(a.env_steps, b.env_steps);
    EXPECT_EQ(a.critic_loss, b.critic_loss);
    EXPECT_EQ(a.mean_c, b.mean_c);
    EXPECT_EQ(a.inference_log_likelihood, b.inference_log_likelihood);
    EXPECT_TRUE((a.kl.array() == b.kl.array()).all());
    for (std::size_t t = 0; t < a.task_return.size(); ++t)
      EXPECT_TRUE(a.task_return[t] == b.task_return[t] || (std::isnan(a.task_return[t]) && std::isnan(b.task_return[t])));
  }
  EXPECT_TRUE((policy[0].array() == policy[1].array()).all());
  EXPECT_TRUE((critic[0].array() == critic[1].array()).all());
  EXPECT_TRUE((embedding[0].array() == embedding[1].array()).all());
  EXPECT_TRUE((inference[0].array() == inference[1].array()).all());
  // the schedule: updates = ratio × (steps − warm-up)
  EXPECT_EQ(runs[0].back().updates, static_cast<std::int64_t>(0.25 * (runs[0].back().env_steps - 200)));
}

TEST(Trainer, QsRecentBatchesLeaveTheUpdatesBatchesAsTheyWere) {
  // inference.recent_transitions draws q's batches from their own stream. With α2 = 0 q feeds nothing back, so
  // the policy, critic and embedding end bit-identical to a run without the option, and q differs.
  dynamics::PointMass env(twoGoal());
  LearnerConfig c = smallConfig();
  c.alpha2 = 0;
  LearnerConfig r = c;
  r.inference.recent_transitions = 150;
  Trainer a(env.spec(), c, 42), b(env.spec(), r, 42);
  a.train(env, 1000);
  b.train(env, 1000);
  ASSERT_GT(a.learner().updates(), 100);
  EXPECT_TRUE((a.learner().policyNet().params().array() == b.learner().policyNet().params().array()).all());
  EXPECT_TRUE((a.learner().criticNet().params().array() == b.learner().criticNet().params().array()).all());
  EXPECT_TRUE((a.learner().embeddingNet().params().array() == b.learner().embeddingNet().params().array()).all());
  EXPECT_FALSE((a.learner().inferenceNet().params().array() == b.learner().inferenceNet().params().array()).all());
}

// replay.relabel_fraction: the run stays reproducible, and relabelled sequences change what is learned.
TEST(Trainer, RelabellingIsReproducibleAndChangesTheUpdates) {
  dynamics::PointMass env(twoGoal());
  LearnerConfig c = smallConfig();
  LearnerConfig r = c;
  r.replay.relabel_fraction = 0.5;
  Trainer plain(env.spec(), c, 42), a(env.spec(), r, 42), b(env.spec(), r, 42);
  plain.train(env, 800);
  a.train(env, 800);
  b.train(env, 800);
  ASSERT_GT(a.learner().updates(), 100);
  EXPECT_TRUE((a.learner().criticNet().params().array() == b.learner().criticNet().params().array()).all());
  EXPECT_TRUE((a.learner().embeddingNet().params().array() == b.learner().embeddingNet().params().array()).all());
  EXPECT_FALSE((a.learner().criticNet().params().array() == plain.learner().criticNet().params().array()).all());
}

// A two-task scene that does not say what another task would have paid (no Environment::taskReward).
class NoTaskReward final : public dynamics::Environment {
 public:
  NoTaskReward() : inner_(twoGoal()) {}
  const dynamics::EnvSpec& spec() const override { return inner_.spec(); }
  Eigen::VectorXd reset(int task, Rng& rng) override { return inner_.reset(task, rng); }
  dynamics::StepResult step(const Eigen::VectorXd& a) override { return inner_.step(a); }
  std::unique_ptr<dynamics::Environment> clone() const override { return std::make_unique<NoTaskReward>(); }
  const dynamics::EnvCounters& counters() const override { return inner_.counters(); }
  int task() const override { return inner_.task(); }

 private:
  dynamics::PointMass inner_;
};

TEST(Trainer, RelabellingOnASceneWithoutTaskRewardsIsAConfigErrorBeforeAnyStep) {
  NoTaskReward env;
  LearnerConfig c = smallConfig();
  c.replay.relabel_fraction = 0.5;
  Trainer t(env.spec(), c, 1);
  try {
    t.train(env, 400);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("replay.relabel_fraction"), std::string::npos) << e.what();
  }
  EXPECT_EQ(t.envSteps(), 0);
  c.replay.relabel_fraction = 0;  // without relabelling the scene is fine
  Trainer u(env.spec(), c, 1);
  EXPECT_NO_THROW(u.train(env, 300));
}

TEST(Trainer, ThreadedModeRunsAndHoldsTheReplayRatio) {
  dynamics::PointMass env(twoGoal());
  LearnerConfig c = smallConfig();
  c.trainer.deterministic = false;
  c.actor.threads = 2;
  c.actor.param_refresh = 5;
  Trainer t(env.spec(), c, 3);
  std::int64_t last_steps = 0;
  int reports = 0;
  t.train(env, 1200, [&](const TrainMetrics&) { ++reports; }, [&](std::int64_t s, std::int64_t) { last_steps = s; });
  EXPECT_GE(t.envSteps(), 1200);
  EXPECT_EQ(last_steps, t.envSteps());
  EXPECT_EQ(t.learner().updates() + t.learner().skippedUpdates(),
            static_cast<std::int64_t>(0.25 * (t.envSteps() - 200)));
  EXPECT_GT(reports, 0);
}

TEST(Trainer, EmbeddingVariantSeparatesTheTwoGoalTasks) {
  dynamics::PointMass env(twoGoal());
  LearnerConfig c = smallConfig();
  c.alpha1 = 1e-3;
  c.alpha2 = 1e-2;
  c.alpha3 = 1e-3;
  c.trainer.replay_ratio = 0.5;
  c.trainer.metrics_period = 200;
  Trainer t(env.spec(), c, 1);
  const auto t0 = std::chrono::steady_clock::now();
  TrainMetrics last;
  t.train(env, 12000, [&](const TrainMetrics& m) { last = m; });
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const Eigen::MatrixXf p = t.learner().embeddingParams();
  const double dist = (p.col(0).head(3) - p.col(1).head(3)).norm();
  std::printf("two-goal: KL(t0||t1) %.2f KL(t1||t0) %.2f |mu0-mu1| %.2f returns %.2f %.2f, %.1f s\n", last.kl(0, 1),
              last.kl(1, 0), dist, last.task_return[0], last.task_return[1], seconds);
  EXPECT_GT(std::min(last.kl(0, 1), last.kl(1, 0)), 1.0);
}

}  // namespace
}  // namespace skillspace::agent
