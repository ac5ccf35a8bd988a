// Acting and learning (paper section 6: asynchronous workers, synchronous updates; docs/DESIGN.md "Acting and
// learning"). A Trainer owns the learner, the replay and the actors:
//   - deterministic mode (trainer.deterministic = true): one thread; collect one episode, then run the
//     updates the replay ratio allows; every output is bit-identical for the same seed (wall time aside);
//   - threaded mode: actor.threads actor threads, each with its own environment clone, RNG and parameter
//     snapshot (refreshed every actor.param_refresh updates), feeding the replay; the calling thread is the
//     learner. The replay ratio (updates per environment step after the warm-up) is held whatever the
//     thread count: the learner waits for data, actors wait when more than trainer.max_lag_steps ahead.
// Tasks are assigned round-robin per actor (actor k starts at task k mod T).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "agent/actor.h"
#include "agent/learner_config.h"
#include "agent/replay_buffer.h"
#include "agent/skill_learner.h"
#include "dynamics/environment.h"

namespace skillspace::agent {

// One report, every trainer.metrics_period updates (and once at the end of train()).
// Averages are over the updates / episodes since the previous report.
struct TrainMetrics {
  std::int64_t updates = 0;            // learner updates applied so far
  std::int64_t skipped_updates = 0;    // updates skipped for a non-finite loss or gradient, so far
  std::int64_t env_steps = 0;          // environment steps so far
  std::int64_t episodes = 0;           // finished episodes so far
  double wall_time_s = 0;              // since the Trainer was constructed
  std::vector<double> task_return;     // per task: mean undiscounted return of the episodes finished since
                                       // the last report (NaN when none)
  std::vector<int> task_episodes;      // per task: how many episodes that mean is over
  double critic_loss = 0;              // ½ mean (Q − Q_ret)²
  double mean_abs_q = 0;
  double mean_c = 0;                   // mean trace c_k
  double actor_objective = 0;
  double inference_log_likelihood = 0; // mean log q_ψ(z|a, s^H) of replayed z (0 without a latent)
  double clipped_fraction = 0;         // fraction of env steps (since the last report) with a clipped action
  double embedding_log_prob = 0;       // mean log p_φ(z|t) of replayed z; inference_log_likelihood minus it
                                       // estimates I(z; a, s^H | t)
  double alpha2 = 0;                   // mean α2 of the updates (the schedule; 0 for every variant but embedding)
  double policy_log_std_at_bound = 0;  // fraction of the policy's log σ outputs at a clamp bound
  double inference_log_std_at_bound = 0;  // the same for q_ψ (Gaussian)
  EmbeddingDiagnostics embedding;      // per task: H[p(z|t)], max |μ| (or |logit|), parameters at a bound
  Eigen::VectorXd embedding_entropy;   // H[p(z|t)] per task (empty without a latent)
  Eigen::MatrixXd kl;                  // KL(p(z|t_i) ‖ p(z|t_j)) (T × T; empty without a latent)
};

using MetricsCallback = std::function<void(const TrainMetrics&)>;
// Called from the learner (calling) thread now and then: (environment steps so far, the budget).
using ProgressCallback = std::function<void(std::int64_t env_steps, std::int64_t budget)>;

class Trainer {
 public:
  // Validates the config; builds the learner (seeded with seed), the replay and the RNGs.
  Trainer(const dynamics::EnvSpec& spec, const LearnerConfig& config, std::uint64_t seed);
  ~Trainer();

  // Runs until env_step_budget environment steps in total (counting earlier calls) have been collected and
  // the updates they allow are done. env is cloned for each actor on the first call (its spec must match).
  void train(const dynamics::Environment& env, std::int64_t env_step_budget, const MetricsCallback& on_metrics = {},
             const ProgressCallback& on_progress = {});

  SkillLearner& learner() { return learner_; }
  const SkillLearner& learner() const { return learner_; }
  ReplayBuffer& replay() { return replay_; }
  std::int64_t envSteps() const { return env_steps_; }
  std::int64_t episodes() const { return episodes_; }
  // RNG states for checkpoints: replay sampling, and one per actor (actor k uses actorRng(k)).
  Rng& sampleRng() { return sample_rng_; }
  Rng& qSampleRng() { return q_sample_rng_; }  // q's recent batches (inference.recent_transitions)
  Rng& actorRng(int k) { return actor_rngs_.at(k); }
  // Checkpoint restore (agent/learner_checkpoint.h): the config, the actors (their parameter snapshots and
  // task rotation) and the episode counters. Call between train() calls only.
  const LearnerConfig& config() const { return config_; }
  int actorCount() const { return static_cast<int>(actors_.size()); }
  Actor& actor(int k) { return *actors_.at(k); }
  int nextTask(int k) const { return next_task_.at(k); }
  void setNextTask(int k, int task) { next_task_.at(k) = task; }
  void setCounters(std::int64_t env_steps, std::int64_t episodes) {
    env_steps_ = env_steps;
    episodes_ = episodes;
  }

  // An evaluation episode with the current parameters (no replay, no counters): a fixed latent (z for the
  // embedding variants) if given, else z ~ p(z|t); mean or sampled actions.
  EpisodeResult runEpisode(dynamics::Environment& env, int task, Rng& rng, const ActOptions& options = {});

 private:
  struct Shared;
  void trainDeterministic(std::int64_t budget, const MetricsCallback& on_metrics, const ProgressCallback& on_progress);
  void trainThreaded(std::int64_t budget, const MetricsCallback& on_metrics, const ProgressCallback& on_progress);
  std::int64_t targetUpdates(std::int64_t env_steps) const;
  void learnOnce();
  void recordEpisode(const EpisodeResult& r);
  void report(const MetricsCallback& on_metrics);

  LearnerConfig config_;
  SkillLearner learner_;
  ReplayBuffer replay_;
  ReplayBatch batch_;
  ReplayBatch q_batch_;  // inference.recent_transitions: q's batch from the last K transitions
  Rng sample_rng_;
  Rng q_sample_rng_;
  std::vector<Rng> actor_rngs_;
  std::vector<std::unique_ptr<dynamics::Environment>> envs_;
  std::vector<std::unique_ptr<Actor>> actors_;
  std::vector<int> next_task_;
  std::int64_t env_steps_ = 0;
  std::int64_t episodes_ = 0;
  std::int64_t clipped_since_ = 0, steps_since_ = 0;
  std::vector<double> return_sum_;
  std::vector<int> return_count_;
  UpdateStats stats_sum_;
  int stats_count_ = 0;
  double start_time_ = 0;
};

}  // namespace skillspace::agent
