// Helpers shared by tests/transfer_test.cpp and tests/transfer_slow_test.cpp: a one-task view of a
// multi-task environment, the small pre-training and transfer configs, a pre-trained checkpoint made once
// per binary, and R_ref (the frozen policy's own return on a pre-training task).
#pragma once

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "agent/actor.h"
#include "agent/learner_checkpoint.h"
#include "agent/transfer.h"
#include "dynamics/point_mass.h"

namespace skillspace::agent::test {

namespace fs = std::filesystem;


// A one-task view of a multi-task environment (task 0 → base task k), optionally keeping only the first
// `keep` observation entries.
class OneTask final : public dynamics::Environment {
 public:
  OneTask(const dynamics::Environment& base, int task, int keep = -1)
      : base_(base.clone()), task_(task), keep_(keep < 0 ? base.spec().observation_size : keep) {
    spec_ = base.spec();
    spec_.task_count = 1;
    spec_.observation_size = keep_;
    spec_.name += "/task" + std::to_string(task);
  }
  const dynamics::EnvSpec& spec() const override { return spec_; }
  Eigen::VectorXd reset(int, Rng& rng) override { return base_->reset(task_, rng).head(keep_); }
  dynamics::StepResult step(const Eigen::VectorXd& a) override {
    dynamics::StepResult r = base_->step(a);
    r.observation = r.observation.head(keep_).eval();
    return r;
  }
  std::unique_ptr<Environment> clone() const override { return std::make_unique<OneTask>(*base_, task_, keep_); }
  const dynamics::EnvCounters& counters() const override { return base_->counters(); }
  int task() const override { return 0; }

 private:
  std::unique_ptr<dynamics::Environment> base_;
  int task_, keep_;
  dynamics::EnvSpec spec_;
};

inline dynamics::PointMassConfig pointMass(const std::string& task_set) {
  dynamics::PointMassConfig p;
  p.task_set = task_set;
  p.horizon = 30;
  return p;
}

inline LearnerConfig pretrainConfig(const std::string& variant) {
  LearnerConfig c;
  c.variant = parseChoice<Variant>(variant, "variant");
  c.policy.hidden = {32, 32};
  c.critic.hidden = {64, 64};
  c.inference.hidden = {32, 32};
  c.policy.learning_rate = c.critic.learning_rate = c.inference.learning_rate = 1e-3;
  c.embedding.learning_rate = 1e-3;
  c.alpha1 = 1e-3;  // the trainer test's values, which separate the point-mass tasks
  c.alpha2 = 1e-2;
  c.alpha3 = 1e-3;
  c.batch_size = 16;
  c.retrace.sequence_length = 4;
  c.trainer.warmup_steps = 300;
  c.trainer.replay_ratio = 0.5;
  c.trainer.metrics_period = 200;
  return c;
}

// The pre-trained checkpoints, made once per binary.
struct Pretrained {
  fs::path dir;
  fs::path embedding, task_id;
  double seconds = 0;
};
inline const Pretrained& pretrained(int embedding_steps) {
  static const Pretrained p = [embedding_steps] {
    Pretrained r;
    r.dir = fs::temp_directory_path() / ("skillspace_transfer_test_" + std::to_string(::getpid()) + "_" + std::to_string(embedding_steps));
    fs::create_directories(r.dir);
    const auto t0 = std::chrono::steady_clock::now();
    dynamics::PointMass env(pointMass("four-directions"));
    {
      Trainer t(env.spec(), pretrainConfig("embedding"), 1);
      t.train(env, embedding_steps);
      r.embedding = r.dir / "embedding.bin";
      saveTrainerCheckpoint(t, r.embedding, false);
    }
    {
      Trainer t(env.spec(), pretrainConfig("task-id"), 1);
      t.train(env, 2000);
      r.task_id = r.dir / "task_id.bin";
      saveTrainerCheckpoint(t, r.task_id, false);
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf("[pre-training] %.1f s\n", r.seconds);
    return r;
  }();
  return p;
}


inline std::string readAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

inline TransferConfig smallTransfer(const std::string& method, const fs::path& checkpoint) {
  TransferConfig tc;
  tc.method = parseChoice<TransferMethod>(method, "method");
  tc.checkpoint = checkpoint.string();
  tc.learner.policy.hidden = {32, 32};
  tc.learner.critic.hidden = {64, 64};
  tc.learner.policy.learning_rate = tc.learner.critic.learning_rate = 1e-3;
  tc.learner.alpha3 = 1e-2;
  tc.learner.batch_size = 16;
  tc.learner.retrace.sequence_length = 4;
  tc.learner.trainer.warmup_steps = 200;
  tc.learner.trainer.replay_ratio = 0.5;
  tc.env_steps = 1000;
  tc.eval_period = 500;
  tc.eval_episodes = 5;
  return tc;
}

// R_ref: the frozen policy's mean return on task k with z ~ p(z|t_k) (sampled actions), n episodes.
inline double referenceReturn(const SkillLearner& l, int task, int n, std::uint64_t seed) {
  dynamics::PointMass env(pointMass("four-directions"));
  Actor actor(l);
  Rng rng(seed);
  double sum = 0;
  for (int e = 0; e < n; ++e) sum += actor.runEpisode(env, task, rng).episode_return;
  return sum / n;
}

}  // namespace skillspace::agent::test
