// Retrace targets for the critic (paper eq. 7, section A.2; Munos et al. 2016; docs/DESIGN.md "Critic").
// The paper typesets eq. 7 loosely; docs/DESIGN.md settles the form used here:
//   Q_ret(s_i,a_i) = Q'(s_i,a_i) + Σ_{j≥i} γ^{j−i} (Π_{k=i+1..j} c_k) [r̂_j + γ E_π Q'(s_{j+1},·) − Q'(s_j,a_j)]
// computed backwards over each sampled sequence, bootstrapped after N steps with E_π Q'(s_N,·) (no λ),
// with zero value after a true terminal and a bootstrap from the stored final observation after a truncation.
#pragma once

#include <Eigen/Core>

namespace skillspace::agent {

struct ReplayBatch;

// retrace.* keys. gamma lives here (not in the learner config) because it is only used by the targets; the
// transfer learner holding z for K_h steps passes γ^{K_h} to calcRetraceTargets explicitly.
struct RetraceConfig {
  int sequence_length = 8;  // N: steps per sampled sequence (the paper does not give N)
  int action_samples = 1;   // M: action samples a ~ π(·|s_{j+1}, z) estimating E_π Q'(s_{j+1},·)
  bool z_ratio = false;     // multiply c_k by p(z|t)/b(z|t) as in the paper's eq. 7; outside Retrace's
                            // guarantee (c_k ≤ π/b no longer holds for Q conditioned on z): an ablation only
  double gamma = 0.99;      // discount (paper Table 1)

  template <class V>
  void visit(V& v) {
    v.field("sequence_length", sequence_length, 1, 1000);
    v.field("action_samples", action_samples, 1, 1000);
    v.field("z_ratio", z_ratio);
    v.field("gamma", gamma, 0.0, 1.0);
  }
  // Throws std::invalid_argument naming the key, e.g.
  // "config: retrace.sequence_length must be in [1, 1000], got 0".
  void validate() const;
};

// c_k = min(1, π(u_k|z,s_k,t) / b(u_k|z,s_k,t))                      (default, keeps Retrace's guarantee)
// c_k = min(1, π(u_k|z,s_k,t) p(z|t) / (b(u_k|z,s_k,t) b(z|t)))      (z_ratio, the paper's eq. 7)
// Computed in log space (no overflow); a NaN log ratio gives a NaN trace. log_p_z and log_b_z are read only
// with z_ratio. All vectors have the same length.
void calcTraces(const Eigen::Ref<const Eigen::VectorXf>& log_pi, const Eigen::Ref<const Eigen::VectorXf>& log_b_u,
                const Eigen::Ref<const Eigen::VectorXf>& log_p_z, const Eigen::Ref<const Eigen::VectorXf>& log_b_z,
                bool z_ratio, Eigen::Ref<Eigen::VectorXf> c);

// Retrace targets over B sequences of N steps; entry b*N + j is step j of sequence b (the ReplayBatch layout).
//   r_hat     r̂_j, the augmented reward (eq. 3)
//   q_target  Q'(s_j, a_j) from the target critic
//   v_next    V'_{j+1} = E_π Q'(s_{j+1},·), at the episode's last step taken at the stored final observation
//   c         c_j (calcTraces); c at a sequence's first step is not used (the product starts at k = i+1)
//   valid     1 for a real step, 0 for padding (valid steps form a prefix of each sequence)
//   terminal  1 if the episode ends after step j with a true terminal (then Q_ret_j = r̂_j)
// A truncation needs no flag: the step bootstraps with v_next like the last step of any sequence.
// q_ret is written for every entry (0 for padding). Accumulates in double.
void calcRetraceTargets(int batch_size, int sequence_length, double gamma,
                        const Eigen::Ref<const Eigen::VectorXf>& r_hat,
                        const Eigen::Ref<const Eigen::VectorXf>& q_target,
                        const Eigen::Ref<const Eigen::VectorXf>& v_next,
                        const Eigen::Ref<const Eigen::VectorXf>& c,
                        const Eigen::Ref<const Eigen::VectorXf>& valid,
                        const Eigen::Ref<const Eigen::VectorXf>& terminal, Eigen::Ref<Eigen::VectorXf> q_ret);

// The same, with B, N, valid and terminal taken from a sampled batch.
void calcRetraceTargets(const ReplayBatch& batch, double gamma, const Eigen::Ref<const Eigen::VectorXf>& r_hat,
                        const Eigen::Ref<const Eigen::VectorXf>& q_target,
                        const Eigen::Ref<const Eigen::VectorXf>& v_next,
                        const Eigen::Ref<const Eigen::VectorXf>& c, Eigen::Ref<Eigen::VectorXf> q_ret);

}  // namespace skillspace::agent
