// The KL divergence between task embeddings p_φ(z|t_i) and p_φ(z|t_j) (section 6.1, Fig. 2 right) in
// closed form for both families, and skill counting: tasks whose embeddings are close (symmetric KL
// below a threshold) are one skill (beyond the paper).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "agent/learner_config.h"

namespace skillspace::analysis {

// The parameters of p_φ(z|t) for every task: one column per task.
struct EmbeddingParams {
  agent::Family family = agent::Family::kGaussian;
  Eigen::MatrixXd mean;     // gaussian: d × T means
  Eigen::MatrixXd log_std;  // gaussian: d × T log standard deviations (already clamped)
  Eigen::MatrixXd logits;   // bernoulli: d × T logits
  int taskCount() const;
};

// K(i, j) = KL(p(z|t_i) ‖ p(z|t_j)), closed form (agent/distributions.h); the diagonal is 0.
Eigen::MatrixXd calcKlMatrix(const EmbeddingParams& p);

// The standard deviation of p(z|t) per dimension and task (d × T): Gaussian exp(log σ); Bernoulli √(p(1−p)),
// p = σ(ℓ), floored at 1e-12.
Eigen::MatrixXd calcEmbeddingStd(const EmbeddingParams& p);

// Groups tasks into skills: i and j share a skill when ½ (K(i,j) + K(j,i)) < threshold, closed
// transitively. Returns the skill index of each task (skills numbered in order of first task).
std::vector<int> groupSkills(const Eigen::MatrixXd& kl, double threshold);
int countSkills(const Eigen::MatrixXd& kl, double threshold);

}  // namespace skillspace::analysis
