// Tests of the learner checkpoints (agent/learner_checkpoint.h): a save/load round trip restores weights,
// optimizer state and RNG streams; K updates + checkpoint (with the replay) + resume in a new Trainer + K more
// equals 2K straight, bit for bit; without the replay the resume diverges (documented); corrupt files and
// other observation sizes are refused, and a failed save leaves the existing file untouched.
#include "agent/learner_checkpoint.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <unistd.h>

#include "dynamics/point_mass.h"

namespace skillspace::agent {
namespace {

namespace fs = std::filesystem;

// 20-step episodes, 5 updates per episode after a 100-step warm-up, a report every 5 updates: every
// train() call ends on a report, so the metrics of a split run equal those of a straight run.
// actor.param_refresh 10: a checkpoint at 55 updates holds a snapshot older than the learner (update 50).
LearnerConfig smallConfig() {
  LearnerConfig c;
  c.policy.hidden = {16, 16};
  c.critic.hidden = {32, 32};
  c.inference.hidden = {16, 16};
  c.policy.learning_rate = c.critic.learning_rate = c.inference.learning_rate = 1e-3;
  c.embedding.learning_rate = 1e-3;
  c.batch_size = 8;
  c.retrace.sequence_length = 4;
  c.critic.target_period = 7;
  c.trainer.warmup_steps = 100;
  c.trainer.replay_ratio = 0.25;
  c.trainer.metrics_period = 5;
  c.actor.param_refresh = 10;
  return c;
}

dynamics::PointMassConfig twoGoal() {
  dynamics::PointMassConfig p;
  p.task_set = "two-goal";
  p.horizon = 20;
  return p;
}

fs::path tempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("skillspace_learner_ckpt_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string readAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}
void writeAll(const fs::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << s;
}

bool same(const Eigen::VectorXf& a, const Eigen::VectorXf& b) {
  return a.size() == b.size() && (a.array() == b.array()).all();
}

void expectSameState(Trainer& a, Trainer& b) {
  auto sa = a.learner().state();
  auto sb = b.learner().state();
  EXPECT_TRUE(same(sa.embedding.params(), sb.embedding.params()));
  EXPECT_TRUE(same(sa.policy.params(), sb.policy.params()));
  EXPECT_TRUE(same(sa.critic.params(), sb.critic.params()));
  EXPECT_TRUE(same(sa.critic_target.params(), sb.critic_target.params()));
  EXPECT_TRUE(same(sa.inference.params(), sb.inference.params()));
  const Adam<float>* aa[] = {&sa.embedding_adam, &sa.policy_adam, &sa.critic_adam, &sa.inference_adam};
  const Adam<float>* ab[] = {&sb.embedding_adam, &sb.policy_adam, &sb.critic_adam, &sb.inference_adam};
  for (int i = 0; i < 4; ++i) {
    EXPECT_TRUE(same(aa[i]->m(), ab[i]->m())) << i;
    EXPECT_TRUE(same(aa[i]->v(), ab[i]->v())) << i;
    EXPECT_EQ(aa[i]->stepCount(), ab[i]->stepCount()) << i;
  }
  EXPECT_EQ(sa.updates, sb.updates);
  EXPECT_EQ(sa.skipped_updates, sb.skipped_updates);
  EXPECT_EQ(a.envSteps(), b.envSteps());
  EXPECT_EQ(a.episodes(), b.episodes());
  ASSERT_EQ(a.actorCount(), b.actorCount());
  for (int k = 0; k < a.actorCount(); ++k) {
    EXPECT_TRUE(same(a.actor(k).policyParams(), b.actor(k).policyParams()));
    EXPECT_TRUE(same(a.actor(k).embeddingParams(), b.actor(k).embeddingParams()));
    EXPECT_EQ(a.nextTask(k), b.nextTask(k));
  }
}

void expectSameMetrics(const TrainMetrics& a, const TrainMetrics& b) {
  EXPECT_EQ(a.updates, b.updates);
  EXPECT_EQ(a.skipped_updates, b.skipped_updates);
  EXPECT_EQ(a.env_steps, b.env_steps);
  EXPECT_EQ(a.episodes, b.episodes);
  EXPECT_EQ(a.critic_loss, b.critic_loss);
  EXPECT_EQ(a.mean_abs_q, b.mean_abs_q);
  EXPECT_EQ(a.mean_c, b.mean_c);
  EXPECT_EQ(a.actor_objective, b.actor_objective);
  EXPECT_EQ(a.inference_log_likelihood, b.inference_log_likelihood);
  EXPECT_EQ(a.clipped_fraction, b.clipped_fraction);
  EXPECT_TRUE((a.embedding_entropy.array() == b.embedding_entropy.array()).all());
  EXPECT_TRUE((a.kl.array() == b.kl.array()).all());
  ASSERT_EQ(a.task_return.size(), b.task_return.size());
  for (std::size_t t = 0; t < a.task_return.size(); ++t)
    EXPECT_TRUE(a.task_return[t] == b.task_return[t] || (std::isnan(a.task_return[t]) && std::isnan(b.task_return[t])));
}

constexpr std::int64_t kHalf = 320;   // 16 episodes: 55 updates
constexpr std::int64_t kFull = 540;   // 27 episodes: 110 updates

TEST(LearnerCheckpoint, SaveAndLoadRestoreWeightsOptimizerStateAndRngStreams) {
  const fs::path dir = tempDir("roundtrip");
  dynamics::PointMass env(twoGoal());
  const LearnerConfig c = smallConfig();
  Trainer a(env.spec(), c, 11);
  a.train(env, kHalf);
  ASSERT_EQ(a.learner().updates(), 55);
  saveTrainerCheckpoint(a, dir / "ck.bin", /*with_replay=*/true);
  Trainer b(env.spec(), c, 999);  // another seed: everything must come from the file
  loadTrainerCheckpoint(b, dir / "ck.bin");
  expectSameState(a, b);
  // the RNG streams continue identically
  EXPECT_EQ(a.sampleRng()(), b.sampleRng()());
  EXPECT_EQ(a.qSampleRng()(), b.qSampleRng()());
  EXPECT_EQ(a.actorRng(0)(), b.actorRng(0)());
  EXPECT_EQ(a.learner().state().rng(), b.learner().state().rng());
  // the replay too: the same bytes
  std::ostringstream ra, rb;
  a.replay().save(ra);
  b.replay().save(rb);
  EXPECT_EQ(ra.str(), rb.str());
  // save; load; save writes the same bytes (the RNGs advanced above on both sides alike)
  saveTrainerCheckpoint(a, dir / "a.bin", true);
  saveTrainerCheckpoint(b, dir / "b.bin", true);
  EXPECT_EQ(readAll(dir / "a.bin"), readAll(dir / "b.bin"));
  fs::remove_all(dir);
}

TEST(LearnerCheckpoint, ResumeWithTheReplayEqualsTheStraightRunBitForBit) {
  // also with q's recent batches (inference.recent_transitions), whose sampler stream the checkpoint carries
  for (const int recent : {0, 60}) {
    SCOPED_TRACE(recent);
    const fs::path dir = tempDir("resume");
    dynamics::PointMass env(twoGoal());
    LearnerConfig c = smallConfig();
    c.inference.recent_transitions = recent;
    std::vector<TrainMetrics> straight, split;
    Trainer s(env.spec(), c, 5);
    s.train(env, kFull, [&](const TrainMetrics& m) { straight.push_back(m); });
    {
      Trainer first(env.spec(), c, 5);
      first.train(env, kHalf, [&](const TrainMetrics& m) { split.push_back(m); });
      saveTrainerCheckpoint(first, dir / "ck.bin", true);
    }  // the first trainer is gone: resume in a new one
    Trainer second(env.spec(), c, 5);
    loadTrainerCheckpoint(second, dir / "ck.bin");
    second.train(env, kFull, [&](const TrainMetrics& m) { split.push_back(m); });
    EXPECT_EQ(s.learner().updates(), 110);
    expectSameState(s, second);
    ASSERT_EQ(straight.size(), split.size());
    ASSERT_GT(straight.size(), 10u);
    for (std::size_t i = 0; i < straight.size(); ++i) {
      SCOPED_TRACE(i);
      expectSameMetrics(straight[i], split[i]);
    }
    fs::remove_all(dir);
  }
}

// Documented behaviour: without the replay the learner continues from an empty buffer, so the run is not
// the straight one (the restored state at load time is still exact).
TEST(LearnerCheckpoint, ResumeWithoutTheReplayRestoresTheStateButIsNotBitIdentical) {
  const fs::path dir = tempDir("noreplay");
  dynamics::PointMass env(twoGoal());
  const LearnerConfig c = smallConfig();
  Trainer s(env.spec(), c, 5);
  s.train(env, kHalf);
  saveTrainerCheckpoint(s, dir / "ck.bin", /*with_replay=*/false);
  Trainer r(env.spec(), c, 5);
  loadTrainerCheckpoint(r, dir / "ck.bin");
  expectSameState(s, r);
  EXPECT_EQ(r.replay().size(), 0);
  s.train(env, kFull);
  r.train(env, kFull);
  EXPECT_EQ(s.learner().updates(), r.learner().updates());
  EXPECT_FALSE(same(s.learner().criticNet().params(), r.learner().criticNet().params()));
  fs::remove_all(dir);
}

TEST(LearnerCheckpoint, CorruptFilesAreRefusedAndTheExistingCheckpointIsLeftUntouched) {
  const fs::path dir = tempDir("corrupt");
  dynamics::PointMass env(twoGoal());
  const LearnerConfig c = smallConfig();
  Trainer a(env.spec(), c, 2);
  a.train(env, kHalf);
  saveTrainerCheckpoint(a, dir / "ck.bin", true);
  const std::string good = readAll(dir / "ck.bin");

  Trainer fresh(env.spec(), c, 3);
  const Eigen::VectorXf before = fresh.learner().policyNet().params();
  auto expectRefused = [&](const std::string& image, const std::string& needle) {
    writeAll(dir / "bad.bin", image);
    try {
      loadTrainerCheckpoint(fresh, dir / "bad.bin");
      ADD_FAILURE() << "accepted a bad file (" << needle << ")";
    } catch (const CheckpointError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    EXPECT_TRUE(same(before, fresh.learner().policyNet().params()));  // nothing restored
    EXPECT_EQ(fresh.learner().updates(), 0);
    EXPECT_EQ(fresh.replay().size(), 0);
  };
  expectRefused(good.substr(0, good.size() / 2), "bad.bin");        // truncated
  std::string flipped = good;
  flipped[flipped.size() / 3] ^= 0x10;
  expectRefused(flipped, "bad.bin");                                 // a flipped byte: the CRC
  std::string version = good;
  version[8] = 7;                                                    // the format version (u32 after the magic)
  expectRefused(version, "version");

  // a save that must fail (a non-finite weight) leaves the previous file as it was
  a.learner().policyNet().params()[0] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(saveTrainerCheckpoint(a, dir / "ck.bin", true), CheckpointError);
  EXPECT_EQ(readAll(dir / "ck.bin"), good);
  EXPECT_FALSE(fs::exists(dir / "ck.bin.tmp"));
  fs::remove_all(dir);
}

TEST(LearnerCheckpoint, ACheckpointOfAnotherObservationSizeIsRefusedNamingIt) {
  const fs::path dir = tempDir("obs");
  dynamics::PointMass env(twoGoal());  // observation size 4
  const LearnerConfig c = smallConfig();
  Trainer a(env.spec(), c, 2);
  saveTrainerCheckpoint(a, dir / "ck.bin", false);
  dynamics::PointMassConfig seq;
  seq.task_set = "sequence";  // observation size 5 (the flag), T = 1
  dynamics::PointMass env5(seq);
  dynamics::EnvSpec spec5 = env5.spec();
  spec5.task_count = 2;  // only the observation differs
  Trainer b(spec5, c, 2);
  try {
    loadTrainerCheckpoint(b, dir / "ck.bin");
    ADD_FAILURE() << "accepted a checkpoint of another observation size";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("observation size is 4 in the checkpoint, expected 5"), std::string::npos)
        << e.what();
  }
  // another network shape is named too
  LearnerConfig wide = c;
  wide.policy.hidden = {16, 24};
  Trainer w(env.spec(), wide, 2);
  try {
    loadTrainerCheckpoint(w, dir / "ck.bin");
    ADD_FAILURE() << "accepted another policy shape";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("policy network layer sizes are 7-16-16-4 in the checkpoint, expected 7-16-24-4"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

TEST(LearnerCheckpoint, ASkillLearnerIsRebuiltFromTheFileAlone) {
  const fs::path dir = tempDir("skill");
  dynamics::PointMass env(twoGoal());
  const LearnerConfig c = smallConfig();
  Trainer a(env.spec(), c, 4);
  a.train(env, kHalf);
  saveTrainerCheckpoint(a, dir / "ck.bin", false);
  const auto l = loadSkillLearner(dir / "ck.bin");
  EXPECT_EQ(l->observationSize(), 4);
  EXPECT_EQ(l->taskCount(), 2);
  EXPECT_EQ(l->config().policy.hidden, c.policy.hidden);
  EXPECT_EQ(l->config().critic.target_period, 7);
  EXPECT_EQ(l->spec().horizon, 20);
  EXPECT_TRUE(same(l->policyNet().params(), a.learner().policyNet().params()));
  EXPECT_TRUE(same(l->embeddingNet().params(), a.learner().embeddingNet().params()));
  EXPECT_TRUE((l->embeddingParams().array() == a.learner().embeddingParams().array()).all());
  fs::remove_all(dir);
}

// A threaded trainer (two actor threads) checkpoints the same state: every actor's snapshot, RNG and next
// task, and a restored threaded trainer goes on training. (Threaded runs are never bit-identical.)
TEST(LearnerCheckpoint, AThreadedTrainerIsRestoredAndGoesOn) {
  const fs::path dir = tempDir("threaded");
  dynamics::PointMass env(twoGoal());
  LearnerConfig c = smallConfig();
  c.trainer.deterministic = false;
  c.actor.threads = 2;
  Trainer a(env.spec(), c, 6);
  a.train(env, kHalf);
  ASSERT_EQ(a.actorCount(), 2);
  ASSERT_GT(a.learner().updates(), 0);
  saveTrainerCheckpoint(a, dir / "ck.bin", true);
  Trainer b(env.spec(), c, 77);
  loadTrainerCheckpoint(b, dir / "ck.bin");
  expectSameState(a, b);
  EXPECT_EQ(a.actorRng(1)(), b.actorRng(1)());
  const std::int64_t updates = b.learner().updates();
  b.train(env, kFull);
  EXPECT_GE(b.envSteps(), kFull);
  EXPECT_GT(b.learner().updates(), updates);
  // a deterministic trainer (one actor) does not accept the two-actor file
  Trainer one(env.spec(), smallConfig(), 6);
  EXPECT_THROW(loadTrainerCheckpoint(one, dir / "ck.bin"), CheckpointError);
  fs::remove_all(dir);
}

// The Bernoulli embedding's logits and the relaxed-sample RNG round-trip too: resume is bit-identical.
TEST(LearnerCheckpoint, ABernoulliEmbeddingResumesBitForBit) {
  const fs::path dir = tempDir("bernoulli");
  dynamics::PointMass env(twoGoal());
  LearnerConfig c = smallConfig();
  c.embedding.family = Family::kBernoulli;
  Trainer s(env.spec(), c, 8);
  s.train(env, kFull);
  {
    Trainer first(env.spec(), c, 8);
    first.train(env, kHalf);
    saveTrainerCheckpoint(first, dir / "ck.bin", true);
  }
  Trainer second(env.spec(), c, 8);
  loadTrainerCheckpoint(second, dir / "ck.bin");
  second.train(env, kFull);
  expectSameState(s, second);
  EXPECT_TRUE((s.learner().embeddingParams().array() == second.learner().embeddingParams().array()).all());
  fs::remove_all(dir);
}

}  // namespace
}  // namespace skillspace::agent
