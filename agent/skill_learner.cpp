// The skill-embedding learner's update (paper sections 3-4, eq. 3, 5, 6, 7, 14, 15; docs/DESIGN.md "The algorithm").
#include "agent/skill_learner.h"

#include <cmath>

#include "agent/distributions.h"
#include "agent/retrace.h"
#include "dynamics/core.h"

namespace skillspace::agent {

namespace {

template <typename M>
double maskedMean(const M& row, const Eigen::VectorXf& valid, double n_valid) {
  double s = 0;
  for (Eigen::Index i = 0; i < valid.size(); ++i)
    if (valid[i] > 0) s += static_cast<double>(row(i));
  return s / n_valid;
}

// Σ 0·g is NaN exactly when some g is ±inf or NaN (and 0 otherwise): one vectorized pass, where Eigen's
// allFinite() compares element by element.
template <typename V>
bool allFiniteFast(const V& g) {
  using Scalar = typename V::Scalar;
  return std::isfinite((g.array() * Scalar(0)).sum());
}

}  // namespace

template <typename Scalar>
SkillLearnerT<Scalar>::SkillLearnerT(const dynamics::EnvSpec& spec, const LearnerConfig& config, std::uint64_t seed)
    : spec_(spec), config_(config), rng_(seed) {
  config_.validate();
  S_ = spec.observation_size;
  A_ = spec.action_size;
  T_ = spec.task_count;
  if (S_ < 1 || A_ < 1 || T_ < 1) throw std::invalid_argument("SkillLearner: the environment spec has an empty size");
  if (config_.variant == Variant::kFlat && T_ != 1)
    throw std::invalid_argument("config: variant = flat needs an environment with one task, got " +
                                std::to_string(T_));
  bernoulli_ = config_.embedding.family == Family::kBernoulli;
  mutual_information_ = config_.inference_reward == InferenceReward::kMutualInformation;
  bound_mode_ = config_.bound_gradient;
  if (config_.hasLatent()) {
    dz_ = config_.embedding.z_size;
    cond_ = dz_;
  } else if (config_.variant == Variant::kTaskId) {
    dz_ = 0;
    cond_ = T_;
  } else {
    dz_ = 0;
    cond_ = 0;
  }
  center_.setZero(A_);
  half_.setOnes(A_);
  if (spec.action_low.size() == A_ && spec.action_high.size() == A_) {
    for (int i = 0; i < A_; ++i) {
      const double lo = spec.action_low[i], hi = spec.action_high[i];
      if (std::isfinite(lo) && std::isfinite(hi) && hi > lo) {
        center_[i] = Scalar(0.5 * (lo + hi));
        half_[i] = Scalar(0.5 * (hi - lo));
      }
    }
  }
  // log σ ≤ log(half the action range) (docs/DESIGN.md): one bound for all dimensions, the widest.
  log_std_max_policy_ = std::log(half_.maxCoeff());
  if (!(Scalar(config_.policy.log_std_min) < log_std_max_policy_))
    throw std::invalid_argument("config: policy.log_std_min must be below log(action half range)");

  const int BN = config_.batch_size * config_.retrace.sequence_length;
  const int M = config_.retrace.action_samples;
  const int critic_in = S_ + A_ + dz_ + (config_.variant == Variant::kFlat ? 0 : T_);
  policy_ = Mlp<Scalar>(S_ + cond_, config_.policy.hidden, 2 * A_, 2 * BN);  // π at (s, z) and (s', z) in one pass
  critic_ = Mlp<Scalar>(critic_in, config_.critic.hidden, 1, BN);
  critic_target_ = Mlp<Scalar>(critic_in, config_.critic.hidden, 1, (M + 1) * BN);
  policy_.init(rng_, Scalar(0.1));
  if (cond_ > 0) policy_.weights(0).rightCols(cond_) *= Scalar(config_.policy.cond_init_scale);
  // raw log-std head starts at init_log_std
  policy_.bias(policy_.layerCount() - 1).tail(A_).setConstant(Scalar(config_.policy.init_log_std));
  critic_.init(rng_);
  critic_target_.copyParamsFrom(critic_);
  if (dz_ > 0) {
    embedding_ = Mlp<Scalar>(T_, {}, bernoulli_ ? dz_ : 2 * dz_, T_);
    embedding_.init(rng_);
    // Gaussian: log-std rows start at embedding.init_log_std (default 0: σ = 1), the means at
    // embedding.init_mean_scale times a random linear map of one-hot(t) (default 1).
    if (!bernoulli_) {
      embedding_.weights(0).topRows(dz_) *= Scalar(config_.embedding.init_mean_scale);
      embedding_.weights(0).bottomRows(dz_).setZero();
      embedding_.bias(0).tail(dz_).setConstant(Scalar(config_.embedding.init_log_std));
    }
    // A per-task table: the bias folded into every task's column, then held at 0 (its gradient is zeroed in
    // computeActorGradient), so each task's parameters move only with that task's own column.
    if (!config_.embedding.shared_bias) {
      embedding_.weights(0).colwise() += embedding_.bias(0);
      embedding_.bias(0).setZero();
    }
    const int q_in = static_cast<int>(config_.inference.inputSize(S_, A_));  // [s^H; a] or s^H
    inference_ = Mlp<Scalar>(q_in, config_.inference.hidden, bernoulli_ ? dz_ : 2 * dz_, BN);
    inference_.init(rng_);
    embedding_adam_ = Adam<Scalar>(embedding_.paramCount(), AdamConfig{config_.embedding.learning_rate});
    inference_adam_ = Adam<Scalar>(inference_.paramCount(), AdamConfig{config_.inference.learning_rate});
  }
  policy_adam_ = Adam<Scalar>(policy_.paramCount(), AdamConfig{config_.policy.learning_rate});
  critic_adam_ = Adam<Scalar>(critic_.paramCount(), AdamConfig{config_.critic.learning_rate});
  identity_T_ = Matrix::Identity(T_, T_);
}

template <typename Scalar>
LearnerStateRefs<Scalar> SkillLearnerT<Scalar>::state() {
  return {embedding_,   policy_,       critic_,      critic_target_, inference_, embedding_adam_,
          policy_adam_, critic_adam_, inference_adam_, rng_,         updates_,   skipped_};
}

template <typename Scalar>
void SkillLearnerT<Scalar>::latentFromBatch(const ReplayBatch& batch, Matrix& cond) const {
  const int BN = batch.columns();
  if (dz_ > 0) {
    cond = batch.z.cast<Scalar>();
  } else if (cond_ > 0) {  // task-id: one-hot(t)
    cond.setZero(cond_, BN);
    for (int i = 0; i < BN; ++i) cond(batch.task[i], i) = Scalar(1);
  } else {
    cond.resize(0, BN);
  }
}

// x = [s; c]
template <typename Scalar>
void SkillLearnerT<Scalar>::buildPolicyInput(const Eigen::Ref<const Matrix>& s, const Eigen::Ref<const Matrix>& cond,
                                             Eigen::Ref<Matrix> x) const {
  x.topRows(S_) = s;
  if (cond_ > 0) x.bottomRows(cond_) = cond;
}

// The critic's input layout, one column per replayed step: [s; a; z; one-hot(t)] (rows S, A, d_z, T; no z for
// task-id and flat, no t for flat), written into x (critic input rows × BN, e.g. a block of the networks' input
// buffer): the one layout of the target critic's blocks, the critic loss and the actor.
template <typename Scalar>
void SkillLearnerT<Scalar>::criticInput(const ReplayBatch& batch, const Eigen::Ref<const Matrix>& s,
                                        const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& z,
                                        Eigen::Ref<Matrix> x) const {
  x.topRows(S_) = s;
  x.middleRows(S_, A_) = a;
  if (dz_ > 0) x.middleRows(S_ + A_, dz_) = z;
  if (config_.variant == Variant::kFlat) return;
  const int rows_offset = S_ + A_ + dz_;
  x.middleRows(rows_offset, T_).setZero();
  for (int i = 0; i < batch.columns(); ++i) x(rows_offset + batch.task[i], i) = Scalar(1);
}

template <typename Scalar>
void SkillLearnerT<Scalar>::headToDistribution(const Eigen::Ref<const Matrix>& raw, Matrix& mean,
                                               Matrix& log_std) const {
  policyHead<Scalar>(raw, center_, half_, Scalar(config_.policy.log_std_min), log_std_max_policy_, mean, log_std);
}

template <typename Scalar>
void SkillLearnerT<Scalar>::embeddingForward(Matrix& params) const {
  params = embedding_.forward(identity_T_);
  if (bernoulli_) {
    const Scalar b = Scalar(config_.embedding.logit_bound);
    params = params.cwiseMax(-b).cwiseMin(b);
  } else {
    params.bottomRows(dz_) = params.bottomRows(dz_)
                                 .cwiseMax(Scalar(config_.embedding.log_std_min))
                                 .cwiseMin(Scalar(config_.embedding.log_std_max));
  }
}

template <typename Scalar>
void SkillLearnerT<Scalar>::drawNoise(const ReplayBatch& batch, UpdateNoise<Scalar>& noise) {
  const int BN = batch.columns();
  const int M = config_.retrace.action_samples;
  noise.eps_next.resize(A_, M * BN);
  noise.eps_a.resize(A_, BN);
  noise.eps_z.resize(dz_, BN);
  DiagGaussian<Scalar>::sampleNoise(rng_, noise.eps_next);
  DiagGaussian<Scalar>::sampleNoise(rng_, noise.eps_a);
  if (dz_ > 0) {
    if (bernoulli_) Bernoulli<Scalar>::sampleNoise(rng_, noise.eps_z);
    else DiagGaussian<Scalar>::sampleNoise(rng_, noise.eps_z);
  }
  // drawn last and only when used, so that input_noise = 0 leaves every other draw where it was
  if (dz_ > 0 && config_.inference.input_noise > 0) {
    noise.eps_q.resize(inference_.inputSize(), BN);
    DiagGaussian<Scalar>::sampleNoise(rng_, noise.eps_q);
  } else {
    noise.eps_q.resize(0, 0);
  }
}

template <typename Scalar>
UpdateStats SkillLearnerT<Scalar>::update(const ReplayBatch& batch, const ReplayBatch* q_batch) {
  drawNoise(batch, noise_);
  UpdateStats stats = computeGradients(batch, noise_, q_batch);
  stats.skipped = !applyGradients();
  return stats;
}

template <typename Scalar>
int SkillLearnerT<Scalar>::relabel(ReplayBatch& batch, const TaskReward& reward) {
  const double fraction = config_.replay.relabel_fraction;
  if (fraction <= 0.0 || T_ < 2) return 0;
  const int N = batch.sequence_length;
  if (batch.relabelled.size() != batch.columns()) batch.relabelled.setZero(batch.columns());
  const bool rewarded_only = config_.replay.relabel_to == RelabelTo::kRewarded;
  Eigen::VectorXd next(S_);
  auto rewardOf = [&](int task, int i) {
    next = batch.s_next.col(i).cast<double>();
    double r = 0.0;
    if (!reward(task, next, r))
      throw std::invalid_argument("replay.relabel_fraction: the scene gives no reward for task " +
                                  std::to_string(task) + " from an observation (Environment::taskReward); set it to 0");
    return r;
  };
  std::vector<int> candidates;
  candidates.reserve(T_);
  int count = 0;
  for (int b = 0; b < batch.batch_size; ++b) {
    if (uniformUnit(rng_) >= fraction) continue;
    const int from = batch.task[b * N];
    int to = 0;
    if (rewarded_only) {  // the other tasks that some valid step of the sequence pays
      candidates.clear();
      for (int t = 0; t < T_; ++t) {
        if (t == from) continue;
        for (int j = 0; j < N; ++j)
          if (batch.valid[b * N + j] > 0 && rewardOf(t, b * N + j) > 0) {
            candidates.push_back(t);
            break;
          }
      }
      if (candidates.empty()) continue;
      to = candidates[static_cast<std::size_t>(uniformIndex(rng_, static_cast<std::int64_t>(candidates.size())))];
    } else {
      to = static_cast<int>(uniformIndex(rng_, T_ - 1));
      if (to >= from) ++to;  // uniform over the T − 1 tasks other than `from`
    }
    double log_b = 0.0;
    Vector z;
    if (dz_ > 0) z = sampleLatent(to, rng_, &log_b);
    for (int j = 0; j < N; ++j) {
      const int i = b * N + j;
      batch.task[i] = to;
      batch.relabelled[i] = 1.0f;
      if (dz_ > 0) {
        batch.z.col(i) = z.template cast<float>();
        batch.log_b_z[i] = static_cast<float>(log_b);
      }
      if (batch.valid[i] > 0) batch.r[i] = static_cast<float>(rewardOf(to, i));
    }
    ++count;
  }
  return count;
}

template <typename Scalar>
UpdateStats SkillLearnerT<Scalar>::computeGradients(const ReplayBatch& batch, const UpdateNoise<Scalar>& noise,
                                                     const ReplayBatch* q_batch) {
  UpdateStats stats;
  policy_.zeroGrad();
  critic_.zeroGrad();
  if (dz_ > 0) {
    embedding_.zeroGrad();
    inference_.zeroGrad();
  }
  computeTargetsAndCriticGradient(batch, noise, stats);
  computeActorGradient(batch, noise, stats);
  if (q_batch && dz_ > 0) {
    // eq. 6 on the recent batch (inference.recent_transitions) with weight w = inference.recent_weight, and on
    // `batch` with 1 − w: q's forward again on q_batch's segments, actions and z, with the same input noise. The
    // reward's log q of `batch` stays in stats.inference_log_likelihood.
    SKILLSPACE_CHECK(q_batch->columns() == batch.columns() && q_batch->s_history.rows() == batch.s_history.rows() &&
                         q_batch->u.rows() == A_ && q_batch->z.rows() == dz_,
                     "SkillLearner: q_batch's shape differs from the update's batch");
    const double w = config_.inference.recent_weight;
    if (w < 1.0) computeInferenceGradient(batch, stats, Scalar(1.0 - w));  // uses batch's forward, still held
    UpdateStats q_stats;
    u_ = q_batch->u.cast<Scalar>();
    latentFromBatch(*q_batch, cond_b_);
    inferenceForward(*q_batch, &noise, q_stats);
    computeInferenceGradient(*q_batch, q_stats, Scalar(w));  // a non-finite gradient skips the update (applyGradients)
  } else {
    computeInferenceGradient(batch, stats);
  }
  last_stats_ = stats;
  return stats;
}

template <typename Scalar>
void SkillLearnerT<Scalar>::computeTargetsAndCriticGradient(const ReplayBatch& batch, const UpdateNoise<Scalar>& noise,
                                                            UpdateStats& stats) {
  const int BN = batch.columns();
  const int M = config_.retrace.action_samples;
  SKILLSPACE_CHECK(batch.s.rows() == S_ && batch.u.rows() == A_ && batch.z.rows() == dz_,
                   "SkillLearner: the batch's state, action or z size differs from the learner's");
  SKILLSPACE_CHECK(noise.eps_next.cols() == M * BN, "SkillLearner: eps_next must have M x BN columns");
  const double n_valid = std::max(1.0, static_cast<double>(batch.valid.sum()));
  const double alpha2 = config_.alpha2At(updates_), alpha3 = config_.alpha3;
  stats.alpha2 = alpha2;

  s_ = batch.s.cast<Scalar>();
  s_next_ = batch.s_next.cast<Scalar>();
  u_ = batch.u.cast<Scalar>();
  latentFromBatch(batch, cond_b_);
  r_hat_f_.resize(BN);
  log_pz_f_.setZero(BN);
  c_f_.resize(BN);
  q_ret_f_.resize(BN);
  log_pi_f_.resize(BN);
  row_a_.resize(BN);
  row_b_.resize(BN);

  // log q_ψ(z|a_j, s_j^H) of the replayed z, with the current ψ (for r̂ and, in computeInferenceGradient, eq. 6)
  inferenceForward(batch, &noise, stats);

  // log p_φ(z|t) of the replayed z with the current φ: the −log p(z|t) of the mutual-information reward, the
  // p(z|t)/b(z|t) of the retrace.z_ratio option, and the I(z; a, s^H | t) estimate of the diagnostics
  if (dz_ > 0) {
    embeddingForward(emb_out_);
    emb_cols_.resize(emb_out_.rows(), BN);  // its own buffer: z_mu_ has another shape (no reallocation per update)
    for (int i = 0; i < BN; ++i) emb_cols_.col(i) = emb_out_.col(batch.task[i]);
    if (bernoulli_) Bernoulli<Scalar>::logPmf(cond_b_, emb_cols_, row_b_);
    else DiagGaussian<Scalar>::logDensity(cond_b_, emb_cols_.topRows(dz_), emb_cols_.bottomRows(dz_), row_b_);
    for (int i = 0; i < BN; ++i) log_pz_f_[i] = static_cast<float>(row_b_[i]);
    stats.embedding_log_prob = maskedMean(log_pz_f_, batch.valid, n_valid);
  }

  // π_θ(·|s_j, z) with the current θ: log π(u_j|s_j,z) for c_j, H[π(·|s_j,z)] for r̂_j; and π_θ(·|s_{j+1}, z) for
  // E_π Q' below: one forward over the 2 BN columns [s, z | s', z]
  {
    auto pol_in = policy_.inputBuffer(2 * BN);
    buildPolicyInput(s_, cond_b_, pol_in.leftCols(BN));
    buildPolicyInput(s_next_, cond_b_, pol_in.rightCols(BN));
  }
  const auto pol_raw_both = policy_.forwardBuffered(2 * BN);
  headToDistribution(pol_raw_both.leftCols(BN), pol_mean_, pol_log_std_);
  headToDistribution(pol_raw_both.rightCols(BN), pol_next_mean_, pol_next_log_std_);
  stats.policy_log_std_at_bound =
      double(Clamp<Scalar>::countAtBound(pol_raw_both.leftCols(BN).bottomRows(A_), Scalar(config_.policy.log_std_min),
                                         log_std_max_policy_)) /
      double(A_ * BN);
  DiagGaussian<Scalar>::logDensity(u_, pol_mean_, pol_log_std_, row_b_);
  for (int i = 0; i < BN; ++i) log_pi_f_[i] = static_cast<float>(row_b_[i]);
  DiagGaussian<Scalar>::entropy(pol_log_std_, row_b_);

  // r̂_j = r_j + α2 log q_ψ(z|a_j, s_j^H) + α3 H[π_θ(·|s_j,z)]   (eq. 3; no gradient flows through r̂)
  // inference_reward = mutual-information: r̂_j = r_j + α2 (log q_ψ(z|a_j, s_j^H) − log p_φ(z|t)) + α3 H[π]
  //   (the per-step form of eq. 2's −CE + H[p(z|t)])
  const double log_p_weight = mutual_information_ ? alpha2 : 0.0;
  for (int i = 0; i < BN; ++i)
    r_hat_f_[i] = batch.valid[i] > 0
                      ? static_cast<float>(batch.r[i] + alpha2 * static_cast<double>(row_a_[i]) -
                                           log_p_weight * static_cast<double>(log_pz_f_[i]) +
                                           alpha3 * static_cast<double>(row_b_[i]))
                      : 0.0f;
  stats.mean_r_hat = maskedMean(r_hat_f_, batch.valid, n_valid);

  // c_k = min(1, π(a_k|z,s_k,t) / b(a_k|z,s_k,t))  [× p(z|t)/b(z|t) with retrace.z_ratio]   (eq. 7)
  calcTraces(log_pi_f_, batch.log_b_u, log_pz_f_, batch.log_b_z, config_.retrace.z_ratio, c_f_);
  stats.mean_c = maskedMean(c_f_, batch.valid, n_valid);

  // E_π Q'(s_{j+1},·; z, t) ≈ (1/M) Σ_m Q'(s_{j+1}, a'_m; z, t),  a'_m = μ + σ ε_m ~ π(·|s_{j+1}, z)   (eq. 7)
  // and Q'(s_j, u_j; z, t), in one forward of the target critic over (M + 1) BN columns.
  // the target critic's input, written into its input buffer: M blocks [s'; a'_m; z; t], then [s; u; z; t]
  auto tgt_in = critic_target_.inputBuffer((M + 1) * BN);
  a_new_.resize(A_, BN);
  for (int m = 0; m < M; ++m) {
    a_new_ = pol_next_mean_ + (pol_next_log_std_.array().exp() * noise.eps_next.middleCols(m * BN, BN).array()).matrix();
    criticInput(batch, s_next_, a_new_, cond_b_, tgt_in.middleCols(m * BN, BN));
  }
  criticInput(batch, s_, u_, cond_b_, tgt_in.middleCols(M * BN, BN));
  {
    const auto q_all = critic_target_.forwardBuffered((M + 1) * BN);
    v_next_f_.resize(BN);
    q_tgt_f_.resize(BN);
    for (int i = 0; i < BN; ++i) {
      double v = 0;
      for (int m = 0; m < M; ++m) v += static_cast<double>(q_all(0, m * BN + i));
      v_next_f_[i] = static_cast<float>(v / M);
      q_tgt_f_[i] = static_cast<float>(q_all(0, M * BN + i));
    }
  }

  // Q_ret_j = r̂_j + γ [E_π Q'(s_{j+1},·) + c_{j+1} (Q_ret_{j+1} − Q'(s_{j+1},a_{j+1}))]   (eq. 7, backwards)
  calcRetraceTargets(batch, config_.retrace.gamma, r_hat_f_, q_tgt_f_, v_next_f_, c_f_, q_ret_f_);

  // L(ω) = ½ mean_j (Q_ω(s_j, u_j; z, t) − Q_ret_j)²   (A.2)
  critic_.inputBuffer(BN) = tgt_in.middleCols(M * BN, BN);  // the same [s; u; z; t]
  const auto q = critic_.forwardBuffered(BN);
  q_grad_.resize(1, BN);
  double loss = 0, abs_q = 0;
  for (int i = 0; i < BN; ++i) {
    const double w = batch.valid[i] > 0 ? 1.0 / n_valid : 0.0;
    const double e = static_cast<double>(q(0, i)) - static_cast<double>(q_ret_f_[i]);
    loss += 0.5 * w * e * e;
    abs_q += w * std::abs(static_cast<double>(q(0, i)));
    q_grad_(0, i) = Scalar(w * e);
  }
  stats.critic_loss = loss;
  stats.mean_abs_q = abs_q;
  critic_.backward(q_grad_, Backprop::kParams);
}

template <typename Scalar>
void SkillLearnerT<Scalar>::computeActorGradient(const ReplayBatch& batch, const UpdateNoise<Scalar>& noise,
                                                 UpdateStats& stats) {
  const int BN = batch.columns();
  const double n_valid = std::max(1.0, static_cast<double>(batch.valid.sum()));
  const Scalar alpha1 = Scalar(config_.alpha1);
  const Scalar tau = Scalar(config_.embedding.temperature);
  row_c_.resize(BN);
  for (int i = 0; i < BN; ++i) row_c_[i] = batch.valid[i] > 0 ? Scalar(1.0 / n_valid) : Scalar(0);  // weights w_j

  // z = g_φ(t, ε_z): Gaussian μ_t + σ_t ε (eq. 14); Bernoulli hard z = 1[z̃ > ½], z̃ = σ((ℓ_t + L)/τ) (eq. 15)
  const Matrix* cond = &cond_b_;
  double entropy_term = 0;
  if (dz_ > 0) {
    emb_out_ = embedding_.forward(identity_T_);  // raw parameters per task
    z_new_.resize(dz_, BN);
    if (bernoulli_) {
      const Scalar b = Scalar(config_.embedding.logit_bound);
      emb_logits_.resize(dz_, T_);
      Clamp<Scalar>::forward(emb_out_, -b, b, emb_logits_);
      z_logits_.resize(dz_, BN);
      for (int i = 0; i < BN; ++i) z_logits_.col(i) = emb_logits_.col(batch.task[i]);
      z_soft_.resize(dz_, BN);
      Bernoulli<Scalar>::relaxedSample(z_logits_, noise.eps_z, tau, z_soft_, z_new_);
      if (!config_.embedding.straight_through) z_new_ = z_soft_;
      task_a_.resize(T_);
      Bernoulli<Scalar>::entropy(emb_logits_, task_a_);
    } else {
      emb_mu_ = emb_out_.topRows(dz_);
      emb_log_std_.resize(dz_, T_);
      Clamp<Scalar>::forward(emb_out_.bottomRows(dz_), Scalar(config_.embedding.log_std_min),
                             Scalar(config_.embedding.log_std_max), emb_log_std_);
      z_mu_.resize(dz_, BN);
      z_log_std_.resize(dz_, BN);
      for (int i = 0; i < BN; ++i) {
        z_mu_.col(i) = emb_mu_.col(batch.task[i]);
        z_log_std_.col(i) = emb_log_std_.col(batch.task[i]);
      }
      DiagGaussian<Scalar>::sample(z_mu_, z_log_std_, noise.eps_z, z_new_);
      task_a_.resize(T_);
      DiagGaussian<Scalar>::entropy(emb_log_std_, task_a_);
    }
    entropy_term = static_cast<double>(task_a_.sum()) / T_;
    cond = &z_new_;
  }
  // KL(p_φ(z|t) ‖ prior) per task, prior N(0, I) or Bernoulli(½): the anchor of LearnerConfig::prior_kl
  double prior_term = 0;
  const double beta = config_.priorKlAt(updates_);
  if (dz_ > 0 && beta > 0) {
    prior_zero_.setZero(dz_, T_);
    task_b_.resize(T_);
    if (bernoulli_) Bernoulli<Scalar>::kl(emb_logits_, prior_zero_, task_b_);
    else DiagGaussian<Scalar>::kl(emb_mu_, emb_log_std_, prior_zero_, prior_zero_, task_b_);
    prior_term = static_cast<double>(task_b_.sum()) / T_;
  }

  // J(θ, φ) = mean_j [Q_ω(s_j, a; z, t) + α3 H[π_θ(·|s_j,z)]] + α1 mean_t H[p_φ(z|t)]   (eq. 5, 14, 15)
  //   − β mean_t KL(p_φ(z|t) ‖ prior)   (LearnerConfig::prior_kl)
  const double embedding_terms = config_.alpha1 * entropy_term - beta * prior_term;
  if (dz_ > 0 && config_.actor_z == ActorZ::kReplay) {
    // θ's gradient at the replay's stored z (the z the states were visited under), φ's at the fresh z; the
    // second pass leaves θ's gradient alone
    stats.actor_objective = actorPass(batch, noise, cond_b_, Backprop::kParams) + embedding_terms;
    stats.embedding_objective = actorPass(batch, noise, z_new_, Backprop::kInput) + embedding_terms;
  } else {
    stats.actor_objective = actorPass(batch, noise, *cond, dz_ > 0 ? Backprop::kParamsAndInput : Backprop::kParams) +
                            embedding_terms;
    stats.embedding_objective = stats.actor_objective;
  }
  if (dz_ == 0) return;
  // ∂/∂z = ∂Q/∂z + ∂(policy terms)/∂z (actorPass, in dz_new_), then back to φ through the reparameterization
  emb_grad_.setZero(emb_out_.rows(), T_);
  task_a_.setConstant(T_, -alpha1 / Scalar(T_));  // ∂(−α1 mean_t H_t)/∂H_t
  const bool prior = beta > 0;
  if (prior) task_b_.setConstant(T_, Scalar(beta) / Scalar(T_));  // ∂(β mean_t KL_t)/∂KL_t
  if (bernoulli_) {
    // straight-through: ∂L/∂ℓ = ∂L/∂z ⊙ z̃ (1 − z̃) / τ   (eq. 15)
    dz_logits_.setZero(dz_, BN);
    Bernoulli<Scalar>::relaxedSampleBackward(z_soft_, tau, dz_new_, dz_logits_);
    dtask_a_.setZero(dz_, T_);
    for (int i = 0; i < BN; ++i) dtask_a_.col(batch.task[i]) += dz_logits_.col(i);
    Bernoulli<Scalar>::entropyBackward(emb_logits_, task_a_, dtask_a_);
    if (prior) Bernoulli<Scalar>::klBackward(emb_logits_, prior_zero_, task_b_, dtask_a_, empty_);
    const Scalar b = Scalar(config_.embedding.logit_bound);
    Clamp<Scalar>::backward(emb_out_, -b, b, dtask_a_, emb_grad_, bound_mode_);
  } else {
    dz_mu_.setZero(dz_, BN);
    dz_log_std_.setZero(dz_, BN);
    DiagGaussian<Scalar>::sampleBackward(z_log_std_, noise.eps_z, dz_new_, dz_mu_, dz_log_std_);
    dtask_a_.setZero(dz_, T_);
    dtask_b_.setZero(dz_, T_);
    for (int i = 0; i < BN; ++i) {
      dtask_a_.col(batch.task[i]) += dz_mu_.col(i);
      dtask_b_.col(batch.task[i]) += dz_log_std_.col(i);
    }
    DiagGaussian<Scalar>::entropyBackward(task_a_, dtask_b_);
    // ∂KL/∂μ = μ, ∂KL/∂log σ = σ² − 1 (against N(0, I))
    if (prior) DiagGaussian<Scalar>::klBackward(emb_mu_, emb_log_std_, prior_zero_, prior_zero_, task_b_, dtask_a_, dtask_b_, empty_, empty_);
    emb_grad_.topRows(dz_) = dtask_a_;
    Clamp<Scalar>::backward(emb_out_.bottomRows(dz_), Scalar(config_.embedding.log_std_min),
                            Scalar(config_.embedding.log_std_max), dtask_b_, emb_grad_.bottomRows(dz_), bound_mode_);
  }
  embedding_.backward(emb_grad_, Backprop::kParams);
  if (!config_.embedding.shared_bias) embedding_.grads().tail(embedding_.bias(0).size()).setZero();
}

// One pass of the actor loss at the conditioning `cond` (the fresh z, the replay's z, one-hot t or nothing):
// a = g_θ(s, cond, ε_a), Q_ω(s, a; cond, t) + α3 H[π_θ(·|s, cond)] with the batch weights row_c_. Adds θ's
// gradient of −J when policy_mode includes kParams, and leaves ∂(−J)/∂cond in dz_new_ when it includes kInput
// (d_z > 0). Returns mean_j [Q + α3 H].
template <typename Scalar>
double SkillLearnerT<Scalar>::actorPass(const ReplayBatch& batch, const UpdateNoise<Scalar>& noise, const Matrix& cond,
                                        Backprop policy_mode) {
  const int BN = batch.columns();
  const Scalar alpha3 = Scalar(config_.alpha3);
  // a = g_θ(s, z, ε_a) = μ_θ(s,z) + σ_θ(s,z) ε_a   (eq. 14)
  buildPolicyInput(s_, cond, policy_.inputBuffer(BN));
  pol_raw_ = policy_.forwardBuffered(BN);
  headToDistribution(pol_raw_, pol_mean_, pol_log_std_);
  a_new_.resize(A_, BN);
  DiagGaussian<Scalar>::sample(pol_mean_, pol_log_std_, noise.eps_a, a_new_);

  // mean_j [Q_ω(s_j, a; z, t) + α3 H[π_θ(·|s_j,z)]]   (eq. 5, 14)
  criticInput(batch, s_, a_new_, cond, critic_.inputBuffer(BN));
  const auto q = critic_.forwardBuffered(BN);
  row_b_.resize(BN);
  DiagGaussian<Scalar>::entropy(pol_log_std_, row_b_);
  double objective = 0;
  for (int i = 0; i < BN; ++i)
    objective += static_cast<double>(row_c_[i]) * (static_cast<double>(q(0, i)) + config_.alpha3 * static_cast<double>(row_b_[i]));

  // Gradients of the loss −J. Through the critic (input only: ω is not trained by the actor loss):
  q_grad_.resize(1, BN);
  q_grad_ = -row_c_;
  const auto dx = critic_.backward(q_grad_, Backprop::kInput);
  da_ = dx.middleRows(S_, A_);
  if (dz_ > 0) dz_new_ = dx.middleRows(S_ + A_, dz_);

  // ∂/∂μ = ∂/∂a, ∂/∂log σ = ∂/∂a ⊙ σ ⊙ ε_a − α3 w_j (∂H/∂log σ = 1)
  dmean_.setZero(A_, BN);
  dlog_std_.setZero(A_, BN);
  DiagGaussian<Scalar>::sampleBackward(pol_log_std_, noise.eps_a, da_, dmean_, dlog_std_);
  row_b_ = -alpha3 * row_c_;
  DiagGaussian<Scalar>::entropyBackward(row_b_, dlog_std_);

  // head: mean = c + h tanh(m) → ∂/∂m = ∂/∂mean ⊙ h ⊙ (1 − tanh²(m)); log σ = clamp(l)
  pol_raw_grad_.setZero(2 * A_, BN);
  pol_raw_grad_.topRows(A_) = (dmean_.array() * (Scalar(1) - pol_raw_.topRows(A_).array().tanh().square())).matrix();
  pol_raw_grad_.topRows(A_).array().colwise() *= half_.array();
  Clamp<Scalar>::backward(pol_raw_.bottomRows(A_), Scalar(config_.policy.log_std_min), log_std_max_policy_, dlog_std_,
                          pol_raw_grad_.bottomRows(A_), bound_mode_);
  const auto dpol = policy_.backward(pol_raw_grad_, policy_mode);
  if (policy_mode != Backprop::kParams) dz_new_ += dpol.bottomRows(dz_);
  return objective;
}


template <typename Scalar>
void SkillLearnerT<Scalar>::inferenceForward(const ReplayBatch& batch, const UpdateNoise<Scalar>* noise,
                                             UpdateStats& stats) {
  // row_a_ = log q_ψ(z|a_j, s_j^H) per column, with the batch's z in cond_b_ and its actions in u_; inf_raw_,
  // inf_mu_, inf_log_std_ keep the forward for computeInferenceGradient. noise: q's input noise (null: none).
  const int BN = batch.columns();
  row_a_.resize(BN);
  row_a_.setZero();
  if (dz_ == 0) return;
  auto hist_in = inference_.inputBuffer(BN);  // [s^H; u], or s^H without inference.reads_action
  hist_in.topRows(batch.s_history.rows()) = batch.s_history.template cast<Scalar>();
  if (config_.inference.reads_action) hist_in.bottomRows(A_) = u_;
  if (noise && config_.inference.input_noise > 0) {  // the coarse observer of inference.input_noise
    SKILLSPACE_CHECK(noise->eps_q.rows() == hist_in.rows() && noise->eps_q.cols() == BN,
                     "SkillLearner: eps_q must have q's input rows x BN columns");
    hist_in += Scalar(config_.inference.inputNoiseAt(updates_)) * noise->eps_q;
  }
  inf_raw_ = inference_.forwardBuffered(BN);
  if (bernoulli_) {
    Bernoulli<Scalar>::logPmf(cond_b_, inf_raw_, row_a_);
  } else {
    inf_mu_ = inf_raw_.topRows(dz_);
    inf_log_std_.resize(dz_, BN);
    Clamp<Scalar>::forward(inf_raw_.bottomRows(dz_), Scalar(config_.inference.log_std_min),
                           Scalar(config_.inference.log_std_max), inf_log_std_);
    DiagGaussian<Scalar>::logDensity(cond_b_, inf_mu_, inf_log_std_, row_a_);
    stats.inference_log_std_at_bound =
        double(Clamp<Scalar>::countAtBound(inf_raw_.bottomRows(dz_), Scalar(config_.inference.log_std_min),
                                           Scalar(config_.inference.log_std_max))) /
        double(dz_ * BN);
  }
  q_mask_ = batch.valid;  // eq. 6's columns: the valid ones that relabel() left alone
  if (batch.relabelled.size() == BN) q_mask_.array() *= 1.0f - batch.relabelled.array();
  stats.inference_log_likelihood = maskedMean(row_a_, q_mask_, std::max(1.0, static_cast<double>(q_mask_.sum())));
}

template <typename Scalar>
double SkillLearnerT<Scalar>::fitInference(const ReplayBatch& batch) {
  SKILLSPACE_CHECK(dz_ > 0, "SkillLearner::fitInference: the learner has no latent, so no inference network");
  SKILLSPACE_CHECK(batch.s.rows() == S_ && batch.u.rows() == A_ && batch.z.rows() == dz_,
                   "SkillLearner::fitInference: the batch's state, action or z size differs from the learner's");
  UpdateStats stats;
  u_ = batch.u.cast<Scalar>();
  latentFromBatch(batch, cond_b_);
  inference_.zeroGrad();
  inferenceForward(batch, nullptr, stats);
  computeInferenceGradient(batch, stats);
  const bool finite = std::isfinite(stats.inference_log_likelihood) && allFiniteFast(inference_.grads());
  if (finite) inference_adam_.step(inference_.params(), inference_.grads());
  return stats.inference_log_likelihood;
}

template <typename Scalar>
void SkillLearnerT<Scalar>::computeInferenceGradient(const ReplayBatch& batch, UpdateStats& stats, Scalar weight) {
  (void)stats;
  if (dz_ == 0) return;
  const int BN = batch.columns();
  // max_ψ mean_j log q_ψ(z|a_j, s_j^H) on replayed segments with their stored z   (eq. 6); loss = −mean log q.
  // Uses the forward of inferenceForward on this batch (the same ψ, inputs and z), and its mask: the valid
  // columns that were not relabelled to another task (relabel()).
  SKILLSPACE_CHECK(q_mask_.size() == BN, "SkillLearner: computeInferenceGradient needs inferenceForward on the batch");
  const double n_q = std::max(1.0, static_cast<double>(q_mask_.sum()));
  row_c_.resize(BN);
  for (int i = 0; i < BN; ++i) row_c_[i] = q_mask_[i] > 0 ? Scalar(-1.0 / n_q) * weight : Scalar(0);
  inf_grad_.setZero(inference_.outputSize(), BN);
  if (bernoulli_) {
    Bernoulli<Scalar>::logPmfBackward(cond_b_, inf_raw_, row_c_, inf_grad_);
  } else {
    inf_grad_mu_.setZero(dz_, BN);
    inf_grad_ls_.setZero(dz_, BN);
    DiagGaussian<Scalar>::logDensityBackward(cond_b_, inf_mu_, inf_log_std_, row_c_, empty_, inf_grad_mu_,
                                             inf_grad_ls_);
    inf_grad_.topRows(dz_) = inf_grad_mu_;
    Clamp<Scalar>::backward(inf_raw_.bottomRows(dz_), Scalar(config_.inference.log_std_min),
                            Scalar(config_.inference.log_std_max), inf_grad_ls_, inf_grad_.bottomRows(dz_), bound_mode_);
  }
  inference_.backward(inf_grad_, Backprop::kParams);
}

template <typename Scalar>
bool SkillLearnerT<Scalar>::applyGradients() {
  const bool finite = std::isfinite(last_stats_.critic_loss) && std::isfinite(last_stats_.actor_objective) &&
                      std::isfinite(last_stats_.inference_log_likelihood) && allFiniteFast(policy_.grads()) &&
                      allFiniteFast(critic_.grads()) && (dz_ == 0 || allFiniteFast(embedding_.grads())) &&
                      (dz_ == 0 || allFiniteFast(inference_.grads()));
  if (finite) {
    critic_adam_.step(critic_.params(), critic_.grads());
    policy_adam_.step(policy_.params(), policy_.grads());
    if (dz_ > 0) {
      embedding_adam_.step(embedding_.params(), embedding_.grads());
      inference_adam_.step(inference_.params(), inference_.grads());
    }
    ++updates_;
    // ω' ← ω every critic.target_period updates
    if (updates_ % config_.critic.target_period == 0) critic_target_.copyParamsFrom(critic_);
  } else {
    ++skipped_;
  }
  policy_.zeroGrad();
  critic_.zeroGrad();
  if (dz_ > 0) {
    embedding_.zeroGrad();
    inference_.zeroGrad();
  }
  return finite;
}

// --- queries ---

template <typename Scalar>
typename SkillLearnerT<Scalar>::Matrix SkillLearnerT<Scalar>::embeddingParams() const {
  Matrix p;
  if (dz_ == 0) return p;
  embeddingForward(p);
  return p;
}

template <typename Scalar>
typename SkillLearnerT<Scalar>::Vector SkillLearnerT<Scalar>::embeddingEntropy() const {
  if (dz_ == 0) return Vector();
  const Matrix p = embeddingParams();
  RowVector h(T_);
  if (bernoulli_) Bernoulli<Scalar>::entropy(p, h);
  else DiagGaussian<Scalar>::entropy(p.bottomRows(dz_), h);
  return h.transpose();
}

template <typename Scalar>
EmbeddingDiagnostics SkillLearnerT<Scalar>::embeddingDiagnostics() const {
  EmbeddingDiagnostics d;
  if (dz_ == 0) return d;
  d.entropy = embeddingEntropy().template cast<double>();
  Matrix raw;
  embeddingForward(raw);  // clamped parameters
  const Matrix unclamped = embedding_.forward(identity_T_);
  d.max_abs_mean.resize(T_);
  d.at_bound.resize(T_);
  for (int t = 0; t < T_; ++t) {
    d.max_abs_mean[t] = static_cast<double>(raw.col(t).head(dz_).cwiseAbs().maxCoeff());
    if (bernoulli_) {
      const Scalar b = Scalar(config_.embedding.logit_bound);
      d.at_bound[t] = Clamp<Scalar>::countAtBound(unclamped.col(t), -b, b);
    } else {
      d.at_bound[t] = Clamp<Scalar>::countAtBound(unclamped.col(t).tail(dz_), Scalar(config_.embedding.log_std_min),
                                                  Scalar(config_.embedding.log_std_max));
    }
  }
  return d;
}

template <typename Scalar>
typename SkillLearnerT<Scalar>::Matrix SkillLearnerT<Scalar>::embeddingKl() const {
  if (dz_ == 0) return Matrix();
  const Matrix p = embeddingParams();
  Matrix kl(T_, T_);
  RowVector k(1);
  for (int i = 0; i < T_; ++i)
    for (int j = 0; j < T_; ++j) {
      if (bernoulli_) {
        Bernoulli<Scalar>::kl(p.col(i), p.col(j), k);
      } else {
        DiagGaussian<Scalar>::kl(p.col(i).head(dz_), p.col(i).tail(dz_), p.col(j).head(dz_), p.col(j).tail(dz_), k);
      }
      kl(i, j) = k[0];
    }
  return kl;
}

template <typename Scalar>
typename SkillLearnerT<Scalar>::Vector SkillLearnerT<Scalar>::sampleLatent(int task, Rng& rng, double* log_b) const {
  if (log_b) *log_b = 0;
  if (task < 0 || task >= T_) throw std::invalid_argument("SkillLearner::sampleLatent: task out of range");
  if (dz_ == 0) {
    Vector c = Vector::Zero(cond_);
    if (cond_ > 0) c[task] = Scalar(1);
    return c;
  }
  const Matrix p = embeddingParams();
  Matrix z(dz_, 1), noise(dz_, 1);
  RowVector lp(1);
  if (bernoulli_) {
    Bernoulli<Scalar>::sampleNoise(rng, noise);
    Matrix soft(dz_, 1);
    Bernoulli<Scalar>::relaxedSample(p.col(task), noise, Scalar(config_.embedding.temperature), soft, z);
    Bernoulli<Scalar>::logPmf(z, p.col(task), lp);
  } else {
    DiagGaussian<Scalar>::sampleNoise(rng, noise);
    DiagGaussian<Scalar>::sample(p.col(task).head(dz_), p.col(task).tail(dz_), noise, z);
    DiagGaussian<Scalar>::logDensity(z, p.col(task).head(dz_), p.col(task).tail(dz_), lp);
  }
  if (log_b) *log_b = static_cast<double>(lp[0]);
  return z.col(0);
}

template <typename Scalar>
double SkillLearnerT<Scalar>::latentLogProb(int task, const Eigen::Ref<const Vector>& z) const {
  if (dz_ == 0) return 0;
  const Matrix p = embeddingParams();
  RowVector lp(1);
  if (bernoulli_) Bernoulli<Scalar>::logPmf(z, p.col(task), lp);
  else DiagGaussian<Scalar>::logDensity(z, p.col(task).head(dz_), p.col(task).tail(dz_), lp);
  return static_cast<double>(lp[0]);
}

template <typename Scalar>
void SkillLearnerT<Scalar>::policyDistribution(const Eigen::Ref<const Vector>& obs, const Eigen::Ref<const Vector>& latent,
                                               Eigen::Ref<Vector> mean, Eigen::Ref<Vector> log_std) const {
  Matrix x(S_ + cond_, 1), m, l;
  x.col(0).head(S_) = obs;
  if (cond_ > 0) x.col(0).tail(cond_) = latent;
  const Matrix raw = policy_.forward(x);
  policyHead<Scalar>(raw, center_, half_, Scalar(config_.policy.log_std_min), log_std_max_policy_, m, l);
  mean = m.col(0);
  log_std = l.col(0);
}

template <typename Scalar>
typename SkillLearnerT<Scalar>::Vector SkillLearnerT<Scalar>::inferenceMean(const Eigen::Ref<const Vector>& s_history,
                                                                           const Eigen::Ref<const Vector>& action) const {
  if (dz_ == 0) return Vector();
  Matrix x(inference_.inputSize(), 1);
  x.col(0).head(s_history.size()) = s_history;
  if (config_.inference.reads_action) x.col(0).tail(A_) = action;
  const Matrix raw = inference_.forward(x);
  if (!bernoulli_) return raw.col(0).head(dz_);
  Matrix p(dz_, 1);
  Bernoulli<Scalar>::probabilities(raw, p);
  return p.col(0);
}

// 2 m n k per product: y = W x over the layers
template <typename Scalar>
double SkillLearnerT<Scalar>::forwardFlops(const Mlp<Scalar>& net, int columns) {
  const auto& sz = net.layerSizes();
  double f = 0;
  for (std::size_t l = 0; l + 1 < sz.size(); ++l) f += 2.0 * sz[l] * sz[l + 1] * columns;
  return f;
}

// ∂L/∂W_l = δ_l h_lᵀ on every layer (kParams, kParamsAndInput); W_lᵀ δ_l on the layers above the input, and
// on the input layer too when ∂L/∂x is wanted (kInput, kParamsAndInput)
template <typename Scalar>
double SkillLearnerT<Scalar>::backwardFlops(const Mlp<Scalar>& net, int columns, Backprop what) {
  const auto& sz = net.layerSizes();
  double f = 0;
  for (std::size_t l = 0; l + 1 < sz.size(); ++l) {
    const double mm = 2.0 * sz[l] * sz[l + 1] * columns;
    if (what != Backprop::kInput) f += mm;                   // dW
    if (l > 0 || what != Backprop::kParams) f += mm;         // dX
  }
  return f;
}

template <typename Scalar>
UpdateFlops SkillLearnerT<Scalar>::updateFlops(int BN) const {
  const int M = config_.retrace.action_samples;
  UpdateFlops f;
  // critic part: q_ψ forward (kept for its backward), p_φ forward, π_θ at (s, z) and (s', z), Q' over (M+1) BN,
  // Q_ω forward and backward into ω
  if (dz_ > 0) f.critic += forwardFlops(inference_, BN) + forwardFlops(embedding_, T_);
  f.critic += forwardFlops(policy_, 2 * BN) + forwardFlops(critic_target_, (M + 1) * BN);
  f.critic += forwardFlops(critic_, BN) + backwardFlops(critic_, BN, Backprop::kParams);
  // actor part: p_φ forward; per actor pass π_θ forward, Q_ω forward, ∂Q/∂x, π_θ backward; p_φ backward
  const auto pass = [&](Backprop policy_mode) {
    return forwardFlops(policy_, BN) + forwardFlops(critic_, BN) + backwardFlops(critic_, BN, Backprop::kInput) +
           backwardFlops(policy_, BN, policy_mode);
  };
  if (dz_ > 0 && config_.actor_z == ActorZ::kReplay) f.actor += pass(Backprop::kParams) + pass(Backprop::kInput);
  else f.actor += pass(dz_ > 0 ? Backprop::kParamsAndInput : Backprop::kParams);
  if (dz_ > 0) f.actor += forwardFlops(embedding_, T_) + backwardFlops(embedding_, T_, Backprop::kParams);
  // inference part: q_ψ backward into ψ
  if (dz_ > 0) f.inference += backwardFlops(inference_, BN, Backprop::kParams);
  return f;
}

template class SkillLearnerT<float>;
template class SkillLearnerT<double>;

}  // namespace skillspace::agent
