#include "analysis/inference_error.h"

#include <cmath>
#include <stdexcept>

namespace skillspace::analysis {

std::vector<double> calcInferenceError(const Eigen::MatrixXd& inferred, const Eigen::VectorXd& z) {
  if (inferred.rows() != z.size())
    throw std::invalid_argument("calcInferenceError: inferred has " + std::to_string(inferred.rows()) +
                                " rows, z has " + std::to_string(z.size()) + " dimensions");
  std::vector<double> e(inferred.cols());
  for (Eigen::Index t = 0; t < inferred.cols(); ++t) e[t] = (inferred.col(t) - z).cwiseAbs().mean();
  return e;
}

std::vector<double> calcInferenceError(const Eigen::MatrixXd& inferred, const Eigen::VectorXd& z,
                                       const Eigen::VectorXd& sigma) {
  if (sigma.size() != z.size())
    throw std::invalid_argument("calcInferenceError: sigma has " + std::to_string(sigma.size()) +
                                " dimensions, z has " + std::to_string(z.size()));
  if (!(sigma.array() > 0).all()) throw std::invalid_argument("calcInferenceError: every sigma must be positive");
  std::vector<double> e = calcInferenceError(inferred, z);
  for (Eigen::Index t = 0; t < inferred.cols(); ++t)
    e[t] = ((inferred.col(t) - z).cwiseAbs().array() / sigma.array()).mean();
  return e;
}

double taskMeanPredictorScaledError() { return std::sqrt(2.0 / 3.14159265358979323846); }

}  // namespace skillspace::analysis
