// Adam over a flat parameter vector (appendix A.7.2, Table 1: learning rate 1e-4). See adam.h.
#include "agent/adam.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "dynamics/core.h"

namespace skillspace::agent {

void AdamConfig::validate() const {
  auto fail = [](const std::string& what, double value) {
    throw std::invalid_argument("adam." + what + ", got " + std::to_string(value));
  };
  if (!(learning_rate > 0.0)) fail("learning_rate must be > 0", learning_rate);
  if (!(beta1 >= 0.0 && beta1 < 1.0)) fail("beta1 must be in [0, 1)", beta1);
  if (!(beta2 >= 0.0 && beta2 < 1.0)) fail("beta2 must be in [0, 1)", beta2);
  if (!(epsilon > 0.0)) fail("epsilon must be > 0", epsilon);
}

template <typename Scalar>
Adam<Scalar>::Adam(Eigen::Index param_count, const AdamConfig& config)
    : config_(config), m_(Vector::Zero(param_count)), v_(Vector::Zero(param_count)) {
  config_.validate();
}

template <typename Scalar>
void Adam<Scalar>::step(Eigen::Ref<Vector> params, const Eigen::Ref<const Vector>& grads) {
  SKILLSPACE_CHECK(params.size() == m_.size() && grads.size() == m_.size(),
                   "Adam::step: params (" + std::to_string(params.size()) + ") and grads (" +
                       std::to_string(grads.size()) + ") must have " + std::to_string(m_.size()) + " entries");
  ++step_;
  const Scalar b1 = Scalar(config_.beta1);
  const Scalar b2 = Scalar(config_.beta2);
  const double t = double(step_);
  const Scalar m_scale = Scalar(config_.learning_rate / (1.0 - std::pow(config_.beta1, t)));
  const Scalar v_scale = Scalar(1.0 / (1.0 - std::pow(config_.beta2, t)));
  const Scalar eps = Scalar(config_.epsilon);
  // In blocks that stay in the L1 cache: the three passes over m, v and θ would otherwise each stream the
  // whole vectors (91k floats per network set) from L2. The arithmetic per element is the same as one
  // pass each, so the result is too.
  constexpr Eigen::Index kBlock = 1024;
  const Eigen::Index n = m_.size();
  for (Eigen::Index i = 0; i < n; i += kBlock) {
    const Eigen::Index len = std::min(kBlock, n - i);
    auto m = m_.segment(i, len).array();
    auto v = v_.segment(i, len).array();
    const auto g = grads.segment(i, len).array();
    // m ← β1 m + (1−β1) g,  v ← β2 v + (1−β2) g²
    m = b1 * m + (Scalar(1) - b1) * g;
    v = b2 * v + (Scalar(1) - b2) * g.square();
    // θ ← θ − lr m̂ / (sqrt(v̂) + ε), m̂ = m / (1−β1^t), v̂ = v / (1−β2^t)
    params.segment(i, len).array() -= m_scale * m / ((v_scale * v).sqrt() + eps);
  }
}

template <typename Scalar>
void Adam<Scalar>::setState(const Eigen::Ref<const Vector>& m, const Eigen::Ref<const Vector>& v,
                            long step_count) {
  SKILLSPACE_CHECK(m.size() == m_.size() && v.size() == v_.size() && step_count >= 0,
                   "Adam::setState: state of another size (" + std::to_string(m.size()) + ", " +
                       std::to_string(v.size()) + "; expected " + std::to_string(m_.size()) + ") or t < 0");
  m_ = m;
  v_ = v;
  step_ = step_count;
}

template <typename Scalar>
void Adam<Scalar>::reset() {
  m_.setZero();
  v_.setZero();
  step_ = 0;
}

template <typename Scalar>
void Adam<Scalar>::setLearningRate(double learning_rate) {
  AdamConfig changed = config_;
  changed.learning_rate = learning_rate;
  changed.validate();
  config_ = changed;
}

template class Adam<float>;
template class Adam<double>;

}  // namespace skillspace::agent
