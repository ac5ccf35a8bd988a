// The distributions of sections 3-4 and appendix A.2-A.3, batched, with explicit backward formulas:
//   - the diagonal Gaussian of the policy π_θ(a|s,z), and of a Gaussian embedding p_φ(z|t) and inference
//     network q_ψ(z|a,s^H), reparameterized as x = μ + σ ε, ε ~ N(0, I) (eq. 14);
//   - the multivariate Bernoulli embedding with d logits ℓ, reparameterized by the binary Concrete
//     relaxation z̃ = σ((ℓ + log u − log(1−u))/τ), u ~ U(0,1) (Maddison et al. 2017; eq. 15), with the
//     straight-through estimator: networks see the hard z = 1[z̃ > ½], gradients flow through z̃.
// The log-densities / log pmfs feed importance weights and α2 log q (eq. 3, 7), the entropies the α1 and
// α3 terms (eq. 3, 5), the KLs the embedding analysis (Fig. 2 right).
//
// Conventions (every function is a static member of DiagGaussian<S> / Bernoulli<S> / Clamp<S>):
//   - matrices have one column per sample: rows = dimensions (d), cols = batch (n);
//   - per-sample results (log p, H, KL) are 1 × n row vectors, summed over the d dimensions;
//   - forward functions OVERWRITE their outputs; *Backward functions ADD ∂L/∂input into their grad_*
//     outputs (zero them first), given the upstream gradient ∂L/∂output (grad_log_p, grad_h, ...);
//   - outputs must be pre-sized (nothing is resized); nothing allocates when arguments are matrices, maps or
//     blocks (an expression like `a + b` passed as an input would be evaluated into a temporary);
//   - noise is drawn from the rng passed in, into a buffer the caller keeps (the backward passes of the
//     reparameterized samples need it).
// Scalar: float in production, double for gradient checks (both instantiated in distributions.cpp).
#pragma once

#include <Eigen/Core>
#include <random>

namespace skillspace::agent {

template <typename Scalar>
struct DistributionTypes {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using RowVector = Eigen::Matrix<Scalar, 1, Eigen::Dynamic>;
  using In = Eigen::Ref<const Matrix>;
  using Out = Eigen::Ref<Matrix>;
  // Row vectors may be rows of a column-major matrix (inner stride ≠ 1).
  using RowIn = Eigen::Ref<const RowVector, 0, Eigen::InnerStride<>>;
  using RowOut = Eigen::Ref<RowVector, 0, Eigen::InnerStride<>>;
};

// Element-wise clamp to [lo, hi]. Used for the Gaussian log-std (docs/DESIGN.md: [−5, 2] for embedding and inference,
// the policy's upper bound is log(action bound)) and the Bernoulli logits (saturation, docs/DESIGN.md pitfalls).
// Its backward pass comes in two forms (LearnerConfig::bound_gradient):
//   - kZero, the clamp's own derivative: 1 strictly inside, 0 outside (and on the boundary). A parameter that
//     crosses a bound is then trapped: every term, the entropy that would pull it back included, has zero
//     gradient there, and Adam's momentum carries it further out;
//   - kInward (the default): inside, the same; outside, the upstream gradient passes when a descent step
//     (x ← x − lr ∂L/∂x) moves x back towards the bound, and is 0 when it would push x further out. The
//     forward value is the clamp's either way.
enum class BoundGradient { kZero, kInward };

template <typename Scalar>
struct Clamp {
  using T = DistributionTypes<Scalar>;
  // y = min(max(x, lo), hi)
  static void forward(const typename T::In& x, Scalar lo, Scalar hi, typename T::Out y);
  // kZero:   ∂L/∂x += ∂L/∂y ⊙ 1[lo < x < hi]
  // kInward: ∂L/∂x += ∂L/∂y ⊙ (1[lo < x < hi] + 1[x ≥ hi ∧ ∂L/∂y > 0] + 1[x ≤ lo ∧ ∂L/∂y < 0])
  static void backward(const typename T::In& x, Scalar lo, Scalar hi, const typename T::In& grad_y,
                       typename T::Out grad_x, BoundGradient mode = BoundGradient::kZero);
  // How many entries of x lie at or beyond a bound (x ≤ lo or x ≥ hi).
  static int countAtBound(const typename T::In& x, Scalar lo, Scalar hi);
};

// Diagonal Gaussian N(μ, diag(σ²)) parameterized by μ and log σ (already clamped: see Clamp).
template <typename Scalar>
struct DiagGaussian {
  using T = DistributionTypes<Scalar>;

  // ε ~ N(0, I), filling every entry of eps.
  static void sampleNoise(std::mt19937_64& rng, typename T::Out eps);
  // x = μ + exp(log σ) ⊙ ε   (eq. 14)
  static void sample(const typename T::In& mu, const typename T::In& log_std, const typename T::In& eps,
                     typename T::Out x);
  // ∂L/∂μ += ∂L/∂x,  ∂L/∂log σ += ∂L/∂x ⊙ σ ⊙ ε
  static void sampleBackward(const typename T::In& log_std, const typename T::In& eps,
                             const typename T::In& grad_x, typename T::Out grad_mu,
                             typename T::Out grad_log_std);

  // log N(x; μ, σ) = Σ_i −½ ((x_i − μ_i)/σ_i)² − log σ_i − ½ log 2π
  static void logDensity(const typename T::In& x, const typename T::In& mu, const typename T::In& log_std,
                         typename T::RowOut log_p);
  // with r = (x − μ)/σ:  ∂/∂x = −r/σ,  ∂/∂μ = r/σ,  ∂/∂log σ = r² − 1  (each times ∂L/∂log p)
  // Any of grad_x / grad_mu / grad_log_std may be skipped by passing a 0 × 0 matrix.
  static void logDensityBackward(const typename T::In& x, const typename T::In& mu,
                                 const typename T::In& log_std, const typename T::RowIn& grad_log_p,
                                 typename T::Out grad_x, typename T::Out grad_mu, typename T::Out grad_log_std);

  // H = Σ_i log σ_i + ½ log(2πe)
  static void entropy(const typename T::In& log_std, typename T::RowOut h);
  // ∂H/∂log σ_i = 1
  static void entropyBackward(const typename T::RowIn& grad_h, typename T::Out grad_log_std);

  // KL(p‖q) = Σ_i log σq_i − log σp_i + (σp_i² + (μp_i − μq_i)²) / (2 σq_i²) − ½
  static void kl(const typename T::In& mu_p, const typename T::In& log_std_p, const typename T::In& mu_q,
                 const typename T::In& log_std_q, typename T::RowOut kl);
  // ∂/∂μp = (μp−μq)/σq², ∂/∂μq = −(μp−μq)/σq², ∂/∂log σp = σp²/σq² − 1,
  // ∂/∂log σq = 1 − (σp² + (μp−μq)²)/σq². Any gradient may be skipped with a 0 × 0 matrix.
  static void klBackward(const typename T::In& mu_p, const typename T::In& log_std_p,
                         const typename T::In& mu_q, const typename T::In& log_std_q,
                         const typename T::RowIn& grad_kl, typename T::Out grad_mu_p,
                         typename T::Out grad_log_std_p, typename T::Out grad_mu_q,
                         typename T::Out grad_log_std_q);
};

// d independent Bernoulli bits with logits ℓ: P(z_i = 1) = p_i = σ(ℓ_i).
template <typename Scalar>
struct Bernoulli {
  using T = DistributionTypes<Scalar>;

  // Logistic noise L = log u − log(1−u), u ~ U(0,1) (u = 0 and u = 1 are redrawn), filling every entry.
  static void sampleNoise(std::mt19937_64& rng, typename T::Out noise);
  // z̃ = σ((ℓ + L)/τ) (binary Concrete, eq. 15) and the hard z = 1[z̃ > ½] = 1[ℓ + L > 0] that networks see.
  // P(z = 1) = σ(ℓ) for every τ.
  static void relaxedSample(const typename T::In& logits, const typename T::In& noise, Scalar tau,
                            typename T::Out z_soft, typename T::Out z_hard);
  // Straight-through: ∂L/∂z̃ := ∂L/∂z (the gradient w.r.t. the hard z the networks saw), then
  // ∂L/∂ℓ += ∂L/∂z ⊙ z̃ (1 − z̃) / τ
  static void relaxedSampleBackward(const typename T::In& z_soft, Scalar tau, const typename T::In& grad_z,
                                    typename T::Out grad_logits);

  // log P(z) = Σ_i z_i log p_i + (1 − z_i) log(1 − p_i) = Σ_i z_i ℓ_i − softplus(ℓ_i), for hard z ∈ {0,1}^d
  static void logPmf(const typename T::In& z, const typename T::In& logits, typename T::RowOut log_p);
  // ∂ log P / ∂ℓ_i = z_i − p_i
  static void logPmfBackward(const typename T::In& z, const typename T::In& logits,
                             const typename T::RowIn& grad_log_p, typename T::Out grad_logits);

  // H = Σ_i −p_i log p_i − (1−p_i) log(1−p_i) = Σ_i softplus(ℓ_i) − p_i ℓ_i
  static void entropy(const typename T::In& logits, typename T::RowOut h);
  // ∂H/∂ℓ_i = −ℓ_i p_i (1 − p_i)
  static void entropyBackward(const typename T::In& logits, const typename T::RowIn& grad_h,
                              typename T::Out grad_logits);

  // KL(p‖q) = Σ_i p_i (log p_i − log q_i) + (1−p_i)(log(1−p_i) − log(1−q_i))
  static void kl(const typename T::In& logits_p, const typename T::In& logits_q, typename T::RowOut kl);
  // ∂KL/∂ℓp_i = p_i (1−p_i)(ℓp_i − ℓq_i),  ∂KL/∂ℓq_i = q_i − p_i. Either may be skipped with a 0 × 0 matrix.
  static void klBackward(const typename T::In& logits_p, const typename T::In& logits_q,
                         const typename T::RowIn& grad_kl, typename T::Out grad_logits_p,
                         typename T::Out grad_logits_q);

  // p = σ(ℓ), numerically stable
  static void probabilities(const typename T::In& logits, typename T::Out p);
};

extern template struct Clamp<float>;
extern template struct Clamp<double>;
extern template struct DiagGaussian<float>;
extern template struct DiagGaussian<double>;
extern template struct Bernoulli<float>;
extern template struct Bernoulli<double>;

}  // namespace skillspace::agent
