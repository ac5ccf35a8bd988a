// Diagonal Gaussian (eq. 14) and multivariate Bernoulli with the binary Concrete relaxation (eq. 15,
// Maddison et al. 2017): sampling, log-densities, entropies, KLs and their hand-written gradients.
// See distributions.h for the conventions (rows = dimensions, cols = batch; backward functions add).
#include "agent/distributions.h"

#include <cmath>

#include "dynamics/core.h"

namespace skillspace::agent {
namespace {

constexpr double kHalfLogTwoPi = 0.91893853320467274178;       // ½ log 2π
constexpr double kHalfLogTwoPiE = 1.41893853320467274178;      // ½ log(2πe)

template <typename Derived>
auto softplus(const Eigen::ArrayBase<Derived>& x) {
  // softplus(x) = log(1 + eˣ) = max(x, 0) + log1p(e^{−|x|})
  using Scalar = typename Derived::Scalar;
  return x.max(Scalar(0)) + (-x.abs()).exp().log1p();
}

template <typename Derived>
auto sigmoid(const Eigen::ArrayBase<Derived>& x) {
  // σ(x) = 1 / (1 + e^{−x}); e^{−x} = ∞ gives 0, never NaN
  using Scalar = typename Derived::Scalar;
  return Scalar(1) / (Scalar(1) + (-x).exp());
}

template <typename Out, typename In>
void checkSameShape(const Out& out, const In& in) {
  SKILLSPACE_CHECK(out.rows() == in.rows() && out.cols() == in.cols(), "distributions: shapes differ");
}

}  // namespace

// ---------------------------------------------------------------------------------------------- Clamp

template <typename Scalar>
void Clamp<Scalar>::forward(const typename T::In& x, Scalar lo, Scalar hi, typename T::Out y) {
  checkSameShape(y, x);
  // y = min(max(x, lo), hi)
  y.array() = x.array().max(lo).min(hi);
}

template <typename Scalar>
void Clamp<Scalar>::backward(const typename T::In& x, Scalar lo, Scalar hi, const typename T::In& grad_y,
                             typename T::Out grad_x, BoundGradient mode) {
  checkSameShape(grad_y, x);
  checkSameShape(grad_x, x);
  if (mode == BoundGradient::kZero) {
    // ∂L/∂x += ∂L/∂y ⊙ 1[lo < x < hi]
    grad_x.array() += ((x.array() > lo) && (x.array() < hi)).select(grad_y.array(), Scalar(0));
    return;
  }
  // ∂L/∂x += ∂L/∂y ⊙ (1[lo < x < hi] + 1[x ≥ hi ∧ ∂L/∂y > 0] + 1[x ≤ lo ∧ ∂L/∂y < 0]): outside, only a
  // gradient whose descent step points back inside passes
  const auto g = grad_y.array();
  const auto inside = (x.array() > lo) && (x.array() < hi);
  const auto inward = ((x.array() >= hi) && (g > Scalar(0))) || ((x.array() <= lo) && (g < Scalar(0)));
  grad_x.array() += (inside || inward).select(g, Scalar(0));
}

template <typename Scalar>
int Clamp<Scalar>::countAtBound(const typename T::In& x, Scalar lo, Scalar hi) {
  return static_cast<int>(((x.array() <= lo) || (x.array() >= hi)).count());
}

// --------------------------------------------------------------------------------------- DiagGaussian

template <typename Scalar>
void DiagGaussian<Scalar>::sampleNoise(std::mt19937_64& rng, typename T::Out eps) {
  std::normal_distribution<double> normal(0.0, 1.0);
  for (Eigen::Index j = 0; j < eps.cols(); ++j)
    for (Eigen::Index i = 0; i < eps.rows(); ++i) eps(i, j) = Scalar(normal(rng));
}

template <typename Scalar>
void DiagGaussian<Scalar>::sample(const typename T::In& mu, const typename T::In& log_std,
                                  const typename T::In& eps, typename T::Out x) {
  checkSameShape(log_std, mu);
  checkSameShape(eps, mu);
  checkSameShape(x, mu);
  // x = μ + exp(log σ) ⊙ ε
  x.array() = mu.array() + log_std.array().exp() * eps.array();
}

template <typename Scalar>
void DiagGaussian<Scalar>::sampleBackward(const typename T::In& log_std, const typename T::In& eps,
                                          const typename T::In& grad_x, typename T::Out grad_mu,
                                          typename T::Out grad_log_std) {
  checkSameShape(eps, log_std);
  checkSameShape(grad_x, log_std);
  checkSameShape(grad_mu, log_std);
  checkSameShape(grad_log_std, log_std);
  // ∂x/∂μ = 1,  ∂x/∂log σ = σ ε
  grad_mu += grad_x;
  grad_log_std.array() += grad_x.array() * log_std.array().exp() * eps.array();
}

template <typename Scalar>
void DiagGaussian<Scalar>::logDensity(const typename T::In& x, const typename T::In& mu,
                                      const typename T::In& log_std, typename T::RowOut log_p) {
  checkSameShape(mu, x);
  checkSameShape(log_std, x);
  SKILLSPACE_CHECK(log_p.cols() == x.cols(), "distributions: shapes differ");
  // log N(x; μ, σ) = Σ_i −½ r_i² − log σ_i − ½ log 2π,  r = (x − μ)/σ
  const Scalar d_half_log_two_pi = Scalar(kHalfLogTwoPi * double(x.rows()));
  log_p = (Scalar(-0.5) * ((x.array() - mu.array()) * (-log_std.array()).exp()).square() - log_std.array())
              .colwise()
              .sum()
              .matrix();
  log_p.array() -= d_half_log_two_pi;
}

template <typename Scalar>
void DiagGaussian<Scalar>::logDensityBackward(const typename T::In& x, const typename T::In& mu,
                                              const typename T::In& log_std,
                                              const typename T::RowIn& grad_log_p, typename T::Out grad_x,
                                              typename T::Out grad_mu, typename T::Out grad_log_std) {
  checkSameShape(mu, x);
  checkSameShape(log_std, x);
  SKILLSPACE_CHECK(grad_log_p.cols() == x.cols(), "distributions: shapes differ");
  const auto inv_std = (-log_std.array()).exp();
  const auto r = (x.array() - mu.array()) * inv_std;
  const auto g = grad_log_p.array();
  // ∂ log p/∂x = −r/σ
  if (grad_x.size() != 0) {
    checkSameShape(grad_x, x);
    grad_x.array() -= (r * inv_std).rowwise() * g;
  }
  // ∂ log p/∂μ = r/σ
  if (grad_mu.size() != 0) {
    checkSameShape(grad_mu, x);
    grad_mu.array() += (r * inv_std).rowwise() * g;
  }
  // ∂ log p/∂log σ = r² − 1
  if (grad_log_std.size() != 0) {
    checkSameShape(grad_log_std, x);
    grad_log_std.array() += (r.square() - Scalar(1)).rowwise() * g;
  }
}

template <typename Scalar>
void DiagGaussian<Scalar>::entropy(const typename T::In& log_std, typename T::RowOut h) {
  SKILLSPACE_CHECK(h.cols() == log_std.cols(), "distributions: shapes differ");
  // H = Σ_i log σ_i + ½ log(2πe)
  h = log_std.colwise().sum();
  h.array() += Scalar(kHalfLogTwoPiE * double(log_std.rows()));
}

template <typename Scalar>
void DiagGaussian<Scalar>::entropyBackward(const typename T::RowIn& grad_h, typename T::Out grad_log_std) {
  SKILLSPACE_CHECK(grad_h.cols() == grad_log_std.cols(), "distributions: shapes differ");
  // ∂H/∂log σ_i = 1
  grad_log_std.rowwise() += grad_h;
}

template <typename Scalar>
void DiagGaussian<Scalar>::kl(const typename T::In& mu_p, const typename T::In& log_std_p,
                              const typename T::In& mu_q, const typename T::In& log_std_q,
                              typename T::RowOut kl) {
  checkSameShape(log_std_p, mu_p);
  checkSameShape(mu_q, mu_p);
  checkSameShape(log_std_q, mu_p);
  SKILLSPACE_CHECK(kl.cols() == mu_p.cols(), "distributions: shapes differ");
  // KL(p‖q) = Σ_i log σq − log σp + (σp² + (μp − μq)²) / (2 σq²) − ½
  const auto inv_var_q = (Scalar(-2) * log_std_q.array()).exp();
  const auto var_p = (Scalar(2) * log_std_p.array()).exp();
  kl = (log_std_q.array() - log_std_p.array() +
        Scalar(0.5) * (var_p + (mu_p.array() - mu_q.array()).square()) * inv_var_q - Scalar(0.5))
           .colwise()
           .sum()
           .matrix();
}

template <typename Scalar>
void DiagGaussian<Scalar>::klBackward(const typename T::In& mu_p, const typename T::In& log_std_p,
                                      const typename T::In& mu_q, const typename T::In& log_std_q,
                                      const typename T::RowIn& grad_kl, typename T::Out grad_mu_p,
                                      typename T::Out grad_log_std_p, typename T::Out grad_mu_q,
                                      typename T::Out grad_log_std_q) {
  checkSameShape(log_std_p, mu_p);
  checkSameShape(mu_q, mu_p);
  checkSameShape(log_std_q, mu_p);
  SKILLSPACE_CHECK(grad_kl.cols() == mu_p.cols(), "distributions: shapes differ");
  const auto inv_var_q = (Scalar(-2) * log_std_q.array()).exp();
  const auto var_p = (Scalar(2) * log_std_p.array()).exp();
  const auto diff = mu_p.array() - mu_q.array();
  const auto g = grad_kl.array();
  // ∂KL/∂μp = (μp − μq)/σq²
  if (grad_mu_p.size() != 0) {
    checkSameShape(grad_mu_p, mu_p);
    grad_mu_p.array() += (diff * inv_var_q).rowwise() * g;
  }
  // ∂KL/∂μq = −(μp − μq)/σq²
  if (grad_mu_q.size() != 0) {
    checkSameShape(grad_mu_q, mu_p);
    grad_mu_q.array() -= (diff * inv_var_q).rowwise() * g;
  }
  // ∂KL/∂log σp = σp²/σq² − 1
  if (grad_log_std_p.size() != 0) {
    checkSameShape(grad_log_std_p, mu_p);
    grad_log_std_p.array() += (var_p * inv_var_q - Scalar(1)).rowwise() * g;
  }
  // ∂KL/∂log σq = 1 − (σp² + (μp − μq)²)/σq²
  if (grad_log_std_q.size() != 0) {
    checkSameShape(grad_log_std_q, mu_p);
    grad_log_std_q.array() += (Scalar(1) - (var_p + diff.square()) * inv_var_q).rowwise() * g;
  }
}

// ------------------------------------------------------------------------------------------ Bernoulli

template <typename Scalar>
void Bernoulli<Scalar>::sampleNoise(std::mt19937_64& rng, typename T::Out noise) {
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  for (Eigen::Index j = 0; j < noise.cols(); ++j) {
    for (Eigen::Index i = 0; i < noise.rows(); ++i) {
      double u = uniform(rng);
      while (u <= 0.0 || u >= 1.0) u = uniform(rng);
      // L = log u − log(1 − u)
      noise(i, j) = Scalar(std::log(u) - std::log1p(-u));
    }
  }
}

template <typename Scalar>
void Bernoulli<Scalar>::relaxedSample(const typename T::In& logits, const typename T::In& noise, Scalar tau,
                                      typename T::Out z_soft, typename T::Out z_hard) {
  checkSameShape(noise, logits);
  checkSameShape(z_soft, logits);
  checkSameShape(z_hard, logits);
  SKILLSPACE_CHECK(tau > Scalar(0), "distributions: the Concrete temperature must be positive");
  // z̃ = σ((ℓ + L)/τ)
  z_soft.array() = sigmoid((logits.array() + noise.array()) / tau);
  // z = 1[z̃ > ½] = 1[ℓ + L > 0]
  z_hard.array() = (logits.array() + noise.array() > Scalar(0)).template cast<Scalar>();
}

template <typename Scalar>
void Bernoulli<Scalar>::relaxedSampleBackward(const typename T::In& z_soft, Scalar tau,
                                              const typename T::In& grad_z, typename T::Out grad_logits) {
  checkSameShape(grad_z, z_soft);
  checkSameShape(grad_logits, z_soft);
  // ∂z̃/∂ℓ = z̃ (1 − z̃) / τ; straight-through: ∂L/∂z̃ := ∂L/∂z
  grad_logits.array() += grad_z.array() * z_soft.array() * (Scalar(1) - z_soft.array()) / tau;
}

template <typename Scalar>
void Bernoulli<Scalar>::logPmf(const typename T::In& z, const typename T::In& logits,
                               typename T::RowOut log_p) {
  checkSameShape(logits, z);
  SKILLSPACE_CHECK(log_p.cols() == z.cols(), "distributions: shapes differ");
  // log P(z) = Σ_i z_i ℓ_i − softplus(ℓ_i)
  log_p = (z.array() * logits.array() - softplus(logits.array())).colwise().sum().matrix();
}

template <typename Scalar>
void Bernoulli<Scalar>::logPmfBackward(const typename T::In& z, const typename T::In& logits,
                                       const typename T::RowIn& grad_log_p, typename T::Out grad_logits) {
  checkSameShape(logits, z);
  checkSameShape(grad_logits, z);
  SKILLSPACE_CHECK(grad_log_p.cols() == z.cols(), "distributions: shapes differ");
  // ∂ log P/∂ℓ_i = z_i − σ(ℓ_i)
  grad_logits.array() += (z.array() - sigmoid(logits.array())).rowwise() * grad_log_p.array();
}

template <typename Scalar>
void Bernoulli<Scalar>::entropy(const typename T::In& logits, typename T::RowOut h) {
  SKILLSPACE_CHECK(h.cols() == logits.cols(), "distributions: shapes differ");
  // H = Σ_i softplus(ℓ_i) − σ(ℓ_i) ℓ_i
  h = (softplus(logits.array()) - sigmoid(logits.array()) * logits.array()).colwise().sum().matrix();
}

template <typename Scalar>
void Bernoulli<Scalar>::entropyBackward(const typename T::In& logits, const typename T::RowIn& grad_h,
                                        typename T::Out grad_logits) {
  checkSameShape(grad_logits, logits);
  SKILLSPACE_CHECK(grad_h.cols() == logits.cols(), "distributions: shapes differ");
  // ∂H/∂ℓ_i = −ℓ_i σ(ℓ_i) σ(−ℓ_i)
  grad_logits.array() -=
      (logits.array() * sigmoid(logits.array()) * sigmoid(-logits.array())).rowwise() * grad_h.array();
}

template <typename Scalar>
void Bernoulli<Scalar>::kl(const typename T::In& logits_p, const typename T::In& logits_q,
                           typename T::RowOut kl) {
  checkSameShape(logits_q, logits_p);
  SKILLSPACE_CHECK(kl.cols() == logits_p.cols(), "distributions: shapes differ");
  const auto lp = logits_p.array();
  const auto lq = logits_q.array();
  // KL = Σ_i p (log p − log q) + (1−p)(log(1−p) − log(1−q)),  log p = −softplus(−ℓ), log(1−p) = −softplus(ℓ)
  kl = (sigmoid(lp) * (softplus(-lq) - softplus(-lp)) + sigmoid(-lp) * (softplus(lq) - softplus(lp)))
           .colwise()
           .sum()
           .matrix();
}

template <typename Scalar>
void Bernoulli<Scalar>::klBackward(const typename T::In& logits_p, const typename T::In& logits_q,
                                   const typename T::RowIn& grad_kl, typename T::Out grad_logits_p,
                                   typename T::Out grad_logits_q) {
  checkSameShape(logits_q, logits_p);
  SKILLSPACE_CHECK(grad_kl.cols() == logits_p.cols(), "distributions: shapes differ");
  const auto lp = logits_p.array();
  const auto lq = logits_q.array();
  // ∂KL/∂ℓp = p (1 − p)(ℓp − ℓq)
  if (grad_logits_p.size() != 0) {
    checkSameShape(grad_logits_p, logits_p);
    grad_logits_p.array() += (sigmoid(lp) * sigmoid(-lp) * (lp - lq)).rowwise() * grad_kl.array();
  }
  // ∂KL/∂ℓq = q − p
  if (grad_logits_q.size() != 0) {
    checkSameShape(grad_logits_q, logits_p);
    grad_logits_q.array() += (sigmoid(lq) - sigmoid(lp)).rowwise() * grad_kl.array();
  }
}

template <typename Scalar>
void Bernoulli<Scalar>::probabilities(const typename T::In& logits, typename T::Out p) {
  checkSameShape(p, logits);
  // p = σ(ℓ)
  p.array() = sigmoid(logits.array());
}

template struct Clamp<float>;
template struct Clamp<double>;
template struct DiagGaussian<float>;
template struct DiagGaussian<double>;
template struct Bernoulli<float>;
template struct Bernoulli<double>;

}  // namespace skillspace::agent
