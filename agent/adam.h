// Adam (Kingma & Ba 2015), the optimizer of every network in the paper's appendix A.7.2 (Table 1:
// learning rate 1e-4), over one flat parameter vector (Mlp::params()). It minimizes: pass the gradient
// of a loss (the learner negates the objectives it ascends, eq. 5 and 6).
#pragma once

#include <Eigen/Core>

namespace skillspace::agent {

struct AdamConfig {
  double learning_rate = 1e-4;  // Table 1
  double beta1 = 0.9;           // decay of the first-moment estimate m
  double beta2 = 0.999;         // decay of the second-moment estimate v
  double epsilon = 1e-8;        // added to sqrt(v̂)
  // Throws std::invalid_argument naming the field, e.g. "adam.beta1 must be in [0, 1), got 1".
  void validate() const;
};

template <typename Scalar>
class Adam {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  Adam() = default;
  // State m = v = 0, step 0. Validates the config.
  Adam(Eigen::Index param_count, const AdamConfig& config = {});

  // One update, allocation-free:
  //   m ← β1 m + (1−β1) g,  v ← β2 v + (1−β2) g²,  θ ← θ − lr m̂ / (sqrt(v̂) + ε)
  // with m̂ = m / (1−β1^t), v̂ = v / (1−β2^t) and t the step count after increment.
  void step(Eigen::Ref<Vector> params, const Eigen::Ref<const Vector>& grads);

  // State, for checkpoints: m, v and the step count t.
  const Vector& m() const { return m_; }
  const Vector& v() const { return v_; }
  long stepCount() const { return step_; }
  // Restore a checkpointed state; aborts if the sizes differ from the optimizer's.
  void setState(const Eigen::Ref<const Vector>& m, const Eigen::Ref<const Vector>& v, long step_count);
  void reset();  // m = v = 0, t = 0

  const AdamConfig& config() const { return config_; }
  void setLearningRate(double learning_rate);

 private:
  AdamConfig config_;
  Vector m_;
  Vector v_;
  long step_ = 0;
};

extern template class Adam<float>;
extern template class Adam<double>;

}  // namespace skillspace::agent
