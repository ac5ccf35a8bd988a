#include "analysis/embedding_kl.h"

#include <numeric>
#include <stdexcept>

#include "agent/distributions.h"

namespace skillspace::analysis {

int EmbeddingParams::taskCount() const {
  return static_cast<int>(family == agent::Family::kBernoulli ? logits.cols() : mean.cols());
}

Eigen::MatrixXd calcKlMatrix(const EmbeddingParams& p) {
  const int T = p.taskCount();
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(T, T);
  Eigen::Matrix<double, 1, Eigen::Dynamic> kl(1);
  for (int i = 0; i < T; ++i)
    for (int j = 0; j < T; ++j) {
      if (i == j) continue;
      if (p.family == agent::Family::kGaussian) {
        agent::DiagGaussian<double>::kl(p.mean.col(i), p.log_std.col(i), p.mean.col(j), p.log_std.col(j), kl);
      } else {
        agent::Bernoulli<double>::kl(p.logits.col(i), p.logits.col(j), kl);
      }
      K(i, j) = kl(0);
    }
  return K;
}

std::vector<int> groupSkills(const Eigen::MatrixXd& kl, double threshold) {
  const int T = static_cast<int>(kl.rows());
  std::vector<int> parent(T);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  for (int i = 0; i < T; ++i)
    for (int j = i + 1; j < T; ++j)
      if (0.5 * (kl(i, j) + kl(j, i)) < threshold) parent[find(j)] = find(i);
  std::vector<int> skill(T, -1), root_skill(T, -1);
  int next = 0;
  for (int i = 0; i < T; ++i) {
    const int r = find(i);
    if (root_skill[r] < 0) root_skill[r] = next++;
    skill[i] = root_skill[r];
  }
  return skill;
}

int countSkills(const Eigen::MatrixXd& kl, double threshold) {
  const auto s = groupSkills(kl, threshold);
  int n = 0;
  for (int v : s) n = std::max(n, v + 1);
  return n;
}

Eigen::MatrixXd calcEmbeddingStd(const EmbeddingParams& p) {
  if (p.family == agent::Family::kGaussian) return p.log_std.array().exp().matrix();
  // p = σ(ℓ), std = √(p (1 − p)) = √(σ(ℓ) σ(−ℓ))
  const Eigen::ArrayXXd l = p.logits.array();
  const Eigen::ArrayXXd prob = 1.0 / (1.0 + (-l).exp());
  const Eigen::ArrayXXd comp = 1.0 / (1.0 + l.exp());
  return (prob * comp).sqrt().max(1e-12).matrix();  // floored: a saturated bit (|ℓ| ≳ 55) has std 1e-12
}

}  // namespace skillspace::analysis
