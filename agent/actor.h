// Acting (paper section 4 and A.2; docs/DESIGN.md "z schedule", "Acting and learning"): an actor holds a snapshot of
// the policy π_θ(a|s,z) and the embedding p_φ(z|t), draws z ~ p(z|t) at episode start and holds it for the
// episode, samples the unclipped Gaussian action u ~ π(·|s,z), lets the environment clip it, and records the
// episode for the replay with log b(u|z,s,t) and log b(z|t).
#pragma once

#include <Eigen/Core>
#include <optional>

#include "agent/replay_buffer.h"
#include "agent/skill_learner.h"
#include "dynamics/environment.h"

namespace skillspace::agent {

struct ActOptions {
  // Use this conditioning instead of sampling it (SkillLearner::latentSize() entries; z for the embedding
  // variants, a one-hot or continuous t for task-id). Evaluation and trajectory plots.
  std::optional<Eigen::VectorXf> latent;
  bool mean_action = false;  // act with the policy mean instead of a sample (u = μ, log b still of N(μ, σ))
  int max_steps = -1;        // stop (truncate) after this many steps; -1: the environment's horizon
};

struct EpisodeResult {
  Episode episode;             // ready for ReplayBuffer::add (z and log_b_z are those acted on)
  double episode_return = 0;   // Σ r_j (undiscounted, environment reward)
  int steps = 0;
  int clipped_steps = 0;       // steps where some component of u was outside the action bounds
};

class Actor {
 public:
  // Copies the learner's policy and embedding (a snapshot; the actor never reads the learner afterwards).
  explicit Actor(const SkillLearner& learner);
  // Refresh the snapshot from the learner (the caller makes sure the learner is not updating meanwhile).
  void syncFrom(const SkillLearner& learner);
  // Refresh from flat parameter vectors (as published by the threaded trainer).
  void setParams(const Eigen::VectorXf& policy_params, const Eigen::VectorXf& embedding_params);
  // The snapshot itself (checkpoints): flat parameter vectors (the embedding's is empty without a latent).
  const Eigen::VectorXf& policyParams() const { return policy_.params(); }
  const Eigen::VectorXf& embeddingParams() const { return embedding_.params(); }

  // One episode of `task` on env, all randomness from rng.
  EpisodeResult runEpisode(dynamics::Environment& env, int task, Rng& rng, const ActOptions& options = {});

  // z ~ p(z|t) (or the task-id / flat conditioning) with log b(z|t) from this snapshot.
  Eigen::VectorXf sampleLatent(int task, Rng& rng, double* log_b);

 private:
  int S_, A_, T_, dz_, cond_;
  bool bernoulli_;
  float tau_, logit_bound_, emb_ls_lo_, emb_ls_hi_, pol_ls_lo_, pol_ls_hi_;
  Eigen::VectorXf center_, half_, low_, high_;
  Mlp<float> policy_;
  Mlp<float> embedding_;
  Eigen::MatrixXf identity_T_;
};

}  // namespace skillspace::agent
