// The inference error of appendix A.6, Fig. 5 top. For an episode generated with the embedding sample z
// (held for the episode), at each step t:
//
//   e_t = (1/d) Σ_k | E_q[z_k | a_t, s_t^H] − z_k |
//
// i.e. the absolute difference between the inference network's mean and the z that generated the
// episode, averaged over the d dimensions of z (for a Bernoulli embedding E_q[z_k] is the bit's
// probability). Without the regularizer (α2 = 0) the inference network, trained as a probe, can only
// predict the mean of p(z|t) from behaviour that does not depend on z, which leaves a constant residual
// of about E|z − E[z]|; with it, behaviour varies with z and the error falls along the episode.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace skillspace::analysis {

// inferred: d × steps matrix of E_q[z | a_t, s_t^H]; z: the generating sample (d).
std::vector<double> calcInferenceError(const Eigen::MatrixXd& inferred, const Eigen::VectorXd& z);

// The same error in units of the embedding's spread, so that it measures identifiability and not how far the
// means have drifted:  e_t = (1/d) Σ_k | E_q[z_k | a_t, s_t^H] − z_k | / σ_k,  σ = the standard deviation of
// p(z|t) for the episode's task (Gaussian σ; Bernoulli √(p(1−p))). σ_k must be positive.
std::vector<double> calcInferenceError(const Eigen::MatrixXd& inferred, const Eigen::VectorXd& z,
                                       const Eigen::VectorXd& sigma);

// The σ-scaled error of a predictor that knows only the task's mean μ_t, for a Gaussian p(z|t): with
// z = μ_t + σ ε, |μ_t − z| / σ = |ε|, whose expectation is √(2/π) ≈ 0.798 in every dimension. An inference
// network that reads nothing of z from behaviour cannot do better on average; one whose error is below this
// reads z from the behaviour. (Its raw-units counterpart depends on σ, so there is none.)
double taskMeanPredictorScaledError();

}  // namespace skillspace::analysis
