// The off-policy skill-embedding learner (paper sections 3-4, appendix A.2-A.5; docs/DESIGN.md "The algorithm"):
// the networks p_φ(z|t), π_θ(a|s,z), q_ψ(z|a,s^H), Q_ω(s,a;z,t) with a target copy Q_ω', and one update:
//   r̂ recomputed with the current networks (eq. 3), Retrace targets with E_π Q' from M samples (eq. 7),
//   critic regression (A.2), stochastic value gradients for π_θ and p_φ with α1 H[p(z|t)] and α3 H[π]
//   (eq. 5, 14, 15), inference maximum likelihood (eq. 6).
//
// Usage:
//   SkillLearner learner(env.spec(), config, seed);
//   ReplayBatch batch; replay.sample(B, N, H, rng, batch);
//   UpdateStats stats = learner.update(batch);
// The trainer (agent/trainer.h) runs the actors and calls update(); transfer and the studies use the
// queries below. Variants (config.variant):
//   embedding / no-kl: the policy is conditioned on a latent z (d_z = embedding.z_size);
//   task-id: on one-hot(t) (the "latent" is one-hot(t), of size T; transfer may feed a continuous t);
//   flat: on nothing (latent size 0).
// Everything is templated on the scalar: SkillLearner = SkillLearnerT<float> in production, double in the
// gradient checks (the same code).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "agent/adam.h"
#include "agent/distributions.h"
#include "agent/learner_config.h"
#include "agent/mlp.h"
#include "agent/replay_buffer.h"
#include "dynamics/environment.h"

namespace skillspace::agent {

// What one update measured (means over the valid columns of the batch).
struct UpdateStats {
  bool skipped = false;         // a non-finite loss or gradient: no parameter was changed
  double critic_loss = 0;       // ½ mean (Q_ω − Q_ret)²
  double actor_objective = 0;   // mean Q(s, a; z, t) + α3 H[π] + α1 mean_t H[p(z|t)] − β mean_t KL(p(z|t) ‖ prior)
  double embedding_objective = 0;  // the objective φ ascends: the same at the fresh z (equal to actor_objective
                                   // unless actor_z = replay, where θ's is at the replay's z)
  double inference_log_likelihood = 0;  // mean log q_ψ(z|a, s^H) of the replayed z (before its step)
  double mean_abs_q = 0;        // mean |Q_ω(s_j, u_j)|
  double mean_c = 0;            // mean trace c_k
  double mean_r_hat = 0;
  double embedding_log_prob = 0;  // mean log p_φ(z|t) of the replayed z, current φ (0 without a latent);
                                  // inference_log_likelihood − embedding_log_prob estimates I(z; a, s^H | t)
  double alpha2 = 0;              // the α2 this update used (LearnerConfig::alpha2At)
  double policy_log_std_at_bound = 0;     // fraction of the batch's policy log σ entries at a bound
  double inference_log_std_at_bound = 0;  // the same for q_ψ's log σ (Gaussian; 0 otherwise)
};

// The embedding's state per task (training.csv / embedding.csv diagnostics).
struct EmbeddingDiagnostics {
  Eigen::VectorXd entropy;      // H[p(z|t)]
  Eigen::VectorXd max_abs_mean; // Gaussian: max_k |μ_k|; Bernoulli: max_k |ℓ_k| (the logits)
  Eigen::VectorXi at_bound;     // raw parameters at or beyond their clamp: Gaussian log σ, Bernoulli logits
};

// The random numbers of one update, drawn before any computation (the gradient checks reuse them).
template <typename Scalar>
struct UpdateNoise {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  Matrix eps_next;  // A × (M·BN): actions a' ~ π(·|s_{j+1}, z) for E_π Q'
  Matrix eps_a;     // A × BN: a = g_θ(s, z, ε_a) for the actor
  Matrix eps_z;     // d_z × BN: z = g_φ(t, ε_z) (Gaussian ε or logistic noise)
  Matrix eps_q;     // q's input rows × BN: the inference.input_noise of q's input (empty when it is 0)
};

// The matrix-product FLOPs of one update by part (2 m n k per product; agent/README.md "Performance"): the
// parts of learner_bench (critic = computeTargetsAndCriticGradient, actor, inference). Element-wise work
// (activations, heads, distributions, Adam) is not counted.
struct UpdateFlops {
  double critic = 0;
  double actor = 0;
  double inference = 0;
  double total() const { return critic + actor + inference; }
};

// All state a checkpoint needs, by reference (networks, optimizers, RNG, counters).
template <typename Scalar>
struct LearnerStateRefs {
  Mlp<Scalar>& embedding;
  Mlp<Scalar>& policy;
  Mlp<Scalar>& critic;
  Mlp<Scalar>& critic_target;
  Mlp<Scalar>& inference;
  Adam<Scalar>& embedding_adam;
  Adam<Scalar>& policy_adam;
  Adam<Scalar>& critic_adam;
  Adam<Scalar>& inference_adam;
  Rng& rng;
  std::int64_t& updates;
  std::int64_t& skipped_updates;
};

template <typename Scalar>
class SkillLearnerT {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using RowVector = Eigen::Matrix<Scalar, 1, Eigen::Dynamic>;

  // Validates the config (std::invalid_argument naming the key); `flat` needs spec.task_count == 1.
  // Networks are initialized from `seed`; the learner's RNG (noise of the updates) is seeded from it too.
  SkillLearnerT(const dynamics::EnvSpec& spec, const LearnerConfig& config, std::uint64_t seed);

  // One full update on a sampled batch (B = config.batch_size sequences of N = retrace.sequence_length
  // steps, history H = inference.history). Draws its noise from the learner's RNG. A non-finite loss or
  // gradient skips the update (counted in skippedUpdates()).
  // q_batch (inference.recent_transitions): when given, eq. 6 is fitted on it with weight inference.recent_weight
  // and on `batch` with the rest; it must have batch's shape. The α2 reward and every other loss use `batch`.
  UpdateStats update(const ReplayBatch& batch, const ReplayBatch* q_batch = nullptr);

  // Relabelling (replay.relabel_fraction; docs/DESIGN.md, "Options added for issue 10"): each sequence of
  // `batch`, with probability relabel_fraction, takes a task t' drawn uniformly among the other tasks
  // (replay.relabel_to = rewarded: among those some valid step of it pays; none, and it stays), a z' ~ p_φ(z|t')
  // for all its steps, log b(z|t') = log p_φ(z'|t') (so retrace.z_ratio's factor is 1), relabelled = 1, and for
  // each valid step the reward r_j = reward(t', s_{j+1}). States, actions and log b(u_j|…) stay: Retrace's
  // c_j = min(1, π(u_j|s_j, z', t') / b(u_j|…)) corrects for the actions having been chosen for another task, and
  // eq. 6 skips relabelled columns, whose z' did not produce their actions. Draws from the learner's RNG only
  // when relabel_fraction > 0. Throws std::invalid_argument when `reward` returns false. Returns the number of
  // sequences relabelled.
  using TaskReward = std::function<bool(int task, const Eigen::Ref<const Eigen::VectorXd>& next_observation,
                                        double& reward)>;
  int relabel(ReplayBatch& batch, const TaskReward& reward);

  // --- the update in parts (tests, the benchmark) ---
  void drawNoise(const ReplayBatch& batch, UpdateNoise<Scalar>& noise);
  // Computes every loss and gradient into the networks' grads() without changing parameters.
  // Gradients: critic ← ∂ critic_loss/∂ω; policy, embedding ← ∂(−actor_objective)/∂(θ, φ);
  // inference ← ∂(−inference_log_likelihood)/∂ψ. Nothing flows through r̂ or Q_ret.
  // inference ← w ∂(−mean log q of q_batch)/∂ψ + (1 − w) ∂(−mean log q of batch)/∂ψ when q_batch is given
  // (w = inference.recent_weight; update's q_batch above).
  UpdateStats computeGradients(const ReplayBatch& batch, const UpdateNoise<Scalar>& noise,
                               const ReplayBatch* q_batch = nullptr);
  // Adam steps on all networks (if every gradient is finite), the target copy every critic.target_period.
  bool applyGradients();
  // The parts separately (the benchmark): each computes its loss and gradients (in the same order as
  // computeGradients), they must be called in this order on the same batch.
  void computeTargetsAndCriticGradient(const ReplayBatch& batch, const UpdateNoise<Scalar>& noise,
                                       UpdateStats& stats);
  void computeActorGradient(const ReplayBatch& batch, const UpdateNoise<Scalar>& noise, UpdateStats& stats);
  // weight scales eq. 6's loss (the gradients accumulate): inference.recent_weight mixes two batches.
  void computeInferenceGradient(const ReplayBatch& batch, UpdateStats& stats, Scalar weight = Scalar(1));

  // Fits q_ψ alone to a batch: one Adam step of eq. 6 (max mean log q_ψ(z|a, s^H) of the batch's stored z), with
  // no input noise, every other network unchanged. Returns the batch's mean log q before the step. For a probe:
  // a fresh learner's q fitted to rollouts of a trained policy (experiments/didactic.h, probe_rollouts).
  // A non-finite loss or gradient leaves ψ unchanged. Needs a latent and the learner's batch shapes (aborts
  // otherwise, as for update()).
  double fitInference(const ReplayBatch& batch);

  // --- queries (transfer, studies, evaluation) ---
  int observationSize() const { return S_; }
  int actionSize() const { return A_; }
  int taskCount() const { return T_; }
  int zSize() const { return dz_; }              // d_z (0 for task-id and flat): what the replay stores
  int latentSize() const { return cond_; }       // size of the policy's conditioning input
  const LearnerConfig& config() const { return config_; }
  const dynamics::EnvSpec& spec() const { return spec_; }

  // The embedding's parameters per task, one column per task: Gaussian [μ; log σ] (2 d_z × T, log σ
  // clamped); Bernoulli the (clamped) logits (d_z × T). Empty for task-id and flat.
  Matrix embeddingParams() const;
  // H[p(z|t)] per task (T), and KL(p(z|t_i) ‖ p(z|t_j)) (T × T). Empty without a latent.
  Vector embeddingEntropy() const;
  EmbeddingDiagnostics embeddingDiagnostics() const;  // empty vectors without a latent
  Matrix embeddingKl() const;
  // The policy's conditioning for task t: z ~ p_φ(z|t) (embedding, no-kl), one-hot(t) (task-id), empty
  // (flat); log_b receives log p(z|t) (0 without a latent).
  Vector sampleLatent(int task, Rng& rng, double* log_b = nullptr) const;
  // log p(z|t) of a given z (0 without a latent).
  double latentLogProb(int task, const Eigen::Ref<const Vector>& z) const;
  // The policy π_θ(·|s, c) at one observation and conditioning c (latentSize()): mean action and log-std.
  void policyDistribution(const Eigen::Ref<const Vector>& obs, const Eigen::Ref<const Vector>& latent,
                          Eigen::Ref<Vector> mean, Eigen::Ref<Vector> log_std) const;
  // E_q[z | a, s^H] for a segment: s_history = [s_{i-H}; ...; s_i] (S(H+1)), action a_i. Gaussian: the mean;
  // Bernoulli: the probabilities. Empty without a latent.
  Vector inferenceMean(const Eigen::Ref<const Vector>& s_history, const Eigen::Ref<const Vector>& action) const;

  // The networks and their state (checkpoints, actor snapshots, transfer).
  Mlp<Scalar>& embeddingNet() { return embedding_; }
  Mlp<Scalar>& policyNet() { return policy_; }
  Mlp<Scalar>& criticNet() { return critic_; }
  Mlp<Scalar>& criticTargetNet() { return critic_target_; }
  Mlp<Scalar>& inferenceNet() { return inference_; }
  const Mlp<Scalar>& embeddingNet() const { return embedding_; }
  const Mlp<Scalar>& policyNet() const { return policy_; }
  const Mlp<Scalar>& inferenceNet() const { return inference_; }
  LearnerStateRefs<Scalar> state();
  std::int64_t updates() const { return updates_; }
  std::int64_t skippedUpdates() const { return skipped_; }

  // The matrix-product FLOPs of one full update at a batch of `columns` = B·N columns, by part (the benchmark).
  UpdateFlops updateFlops(int columns) const;

  // Policy head helpers shared with the actor: raw output [m; l] → mean = c + h tanh(m), log σ = clamp(l).
  const Vector& actionCenter() const { return center_; }
  const Vector& actionHalfRange() const { return half_; }
  Scalar policyLogStdMax() const { return log_std_max_policy_; }

 private:
  void buildPolicyInput(const Eigen::Ref<const Matrix>& s, const Eigen::Ref<const Matrix>& cond,
                        Eigen::Ref<Matrix> x) const;
  void criticInput(const ReplayBatch& batch, const Eigen::Ref<const Matrix>& s, const Eigen::Ref<const Matrix>& a,
                   const Eigen::Ref<const Matrix>& z,
                   Eigen::Ref<Matrix> x) const;
  void headToDistribution(const Eigen::Ref<const Matrix>& raw, Matrix& mean, Matrix& log_std) const;
  void latentFromBatch(const ReplayBatch& batch, Matrix& cond) const;
  void embeddingForward(Matrix& params_per_task) const;
  // log q_ψ(z|a, s^H) of the batch's z into row_a_ (cond_b_ and u_ set from the batch first); noise: q's input
  // noise, or null for none. Keeps the forward for computeInferenceGradient.
  void inferenceForward(const ReplayBatch& batch, const UpdateNoise<Scalar>* noise, UpdateStats& stats);  // on a mutable copy: const queries
  static double forwardFlops(const Mlp<Scalar>& net, int columns);
  static double backwardFlops(const Mlp<Scalar>& net, int columns, Backprop what);
  double actorPass(const ReplayBatch& batch, const UpdateNoise<Scalar>& noise, const Matrix& cond, Backprop policy_mode);

  dynamics::EnvSpec spec_;
  LearnerConfig config_;
  int S_, A_, T_, dz_, cond_;
  bool bernoulli_;
  bool mutual_information_;  // config.inference_reward == mutual-information
  BoundGradient bound_mode_;
  Scalar log_std_max_policy_;
  Vector center_, half_;

  mutable Mlp<Scalar> embedding_;  // forward in const queries uses the activation buffers
  mutable Mlp<Scalar> policy_;
  Mlp<Scalar> critic_;
  mutable Mlp<Scalar> critic_target_;
  mutable Mlp<Scalar> inference_;
  Adam<Scalar> embedding_adam_, policy_adam_, critic_adam_, inference_adam_;
  mutable Rng rng_;
  std::int64_t updates_ = 0;
  std::int64_t skipped_ = 0;

  // Work buffers (sized at the first update for a batch shape; reused).
  Matrix identity_T_;
  Matrix emb_out_, emb_mu_, emb_log_std_, emb_logits_, emb_grad_;
  Matrix s_, s_next_, u_, zb_, cond_b_;
  Matrix pol_raw_, pol_mean_, pol_log_std_, pol_raw_grad_;
  Matrix pol_next_mean_, pol_next_log_std_;
  Matrix q_grad_;
  Matrix z_new_, z_soft_, z_mu_, z_log_std_, z_logits_, dz_new_, dz_mu_, dz_log_std_, dz_logits_;
  Matrix a_new_, da_, dmean_, dlog_std_;
  Matrix inf_raw_, inf_mu_, inf_log_std_, inf_grad_, inf_grad_mu_, inf_grad_ls_, empty_;
  Matrix emb_cols_;    // the embedding's parameters per batch column (log p(z|t) of the replayed z)
  Matrix prior_zero_;  // d_z × T zeros: the prior's μ and log σ (N(0, I)) or logits (Bernoulli(½))
  Matrix dtask_a_, dtask_b_;
  UpdateNoise<Scalar> noise_;
  UpdateStats last_stats_;
  RowVector row_a_, row_b_, row_c_;  // per batch column (BN)
  Eigen::VectorXf q_mask_;           // BN: eq. 6's columns (valid, not relabelled), set by inferenceForward
  RowVector task_a_, task_b_;         // per task (T): their own buffers, so no update resizes one back and forth
  Eigen::VectorXf r_hat_f_, q_tgt_f_, v_next_f_, c_f_, log_pi_f_, log_pz_f_, q_ret_f_, zeros_f_;
};

using SkillLearner = SkillLearnerT<float>;

// The policy head, shared by the learner and the actors: raw network output [m; l] (2A × n) →
//   mean = center + half ⊙ tanh(m)   (bounded mean, docs/DESIGN.md pitfall),  log σ = clamp(l, lo, hi).
template <typename Scalar>
void policyHead(const Eigen::Ref<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>>& raw,
                const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>& center,
                const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>& half, Scalar lo, Scalar hi,
                Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& mean,
                Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& log_std) {
  const Eigen::Index A = center.size();
  mean = (raw.topRows(A).array().tanh().colwise() * half.array()).colwise() + center.array();
  log_std = raw.bottomRows(A).cwiseMax(lo).cwiseMin(hi);
}

extern template class SkillLearnerT<float>;
extern template class SkillLearnerT<double>;

}  // namespace skillspace::agent
