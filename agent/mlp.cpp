// Dense + ELU networks of appendix A.7.2 (policy, critic, inference network) and the linear embedding map
// p_φ(z|t); forward and hand-written backward passes. See mlp.h for the layout and buffer rules.
#include "agent/mlp.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "dynamics/core.h"

namespace skillspace::agent {
namespace {

// Eigen's GEMM packs panels of op(A) (kc × mc) and op(B) (kc × nc) into buffers that live on the stack up
// to EIGEN_STACK_ALLOCATION_LIMIT (128 KB) and on the heap above it. Splitting the product into tiles whose
// panels stay below that keeps forward/backward allocation-free at any layer width and batch size.
// The budget follows the limit (¾ of it; 96 KB at Eigen's default 128 KB), so raising the limit project-wide
// (CMakeLists.txt) gives larger tiles, i.e. fewer and more efficient GEMM calls.
constexpr Eigen::Index kPanelBudgetBytes = Eigen::Index(EIGEN_STACK_ALLOCATION_LIMIT) / 4 * 3;
constexpr Eigen::Index kMaxDepthTile = 256;

// C = op(A) op(B) (or C += ... when accumulate), op = transpose when kTransA / kTransB.
template <bool kTransA, bool kTransB, typename CMat, typename AMat, typename BMat>
void tiledProduct(CMat&& c, const AMat& a, const BMat& b, bool accumulate) {
  using Scalar = typename std::decay_t<CMat>::Scalar;
  const Eigen::Index m = c.rows(), n = c.cols();
  const Eigen::Index k = kTransA ? a.rows() : a.cols();
  const Eigen::Index kb = std::min(k, kMaxDepthTile);
  const Eigen::Index budget = kPanelBudgetBytes / Eigen::Index(sizeof(Scalar)) / std::max<Eigen::Index>(kb, 1);
  const Eigen::Index tile = std::max<Eigen::Index>(16, budget - budget % 16);
  if (!accumulate) c.setZero();
  if (m == 0 || n == 0 || k == 0) return;
  for (Eigen::Index j = 0; j < n; j += tile) {
    const Eigen::Index nj = std::min(tile, n - j);
    for (Eigen::Index i = 0; i < m; i += tile) {
      const Eigen::Index mi = std::min(tile, m - i);
      for (Eigen::Index p = 0; p < k; p += kb) {
        const Eigen::Index kp = std::min(kb, k - p);
        auto c_tile = c.block(i, j, mi, nj);
        if constexpr (kTransA && kTransB) {
          c_tile.noalias() += a.block(p, i, kp, mi).transpose() * b.block(j, p, nj, kp).transpose();
        } else if constexpr (kTransA) {
          c_tile.noalias() += a.block(p, i, kp, mi).transpose() * b.block(p, j, kp, nj);
        } else if constexpr (kTransB) {
          c_tile.noalias() += a.block(i, p, mi, kp) * b.block(j, p, nj, kp).transpose();
        } else {
          c_tile.noalias() += a.block(i, p, mi, kp) * b.block(p, j, kp, nj);
        }
      }
    }
  }
}

}  // namespace

template <typename Scalar>
void Elu<Scalar>::forward(const Eigen::Ref<const Matrix>& z, Eigen::Ref<Matrix> a) {
  // a = z if z > 0 else exp(z) − 1, written as max(z, 0) + (exp(min(z, 0)) − 1): the same values (exp(0) − 1 = 0
  // exactly; NaN propagates), but vectorized. Eigen 3.4's select() is coefficient-wise and would call the scalar
  // libm expf per element (with its slow underflow path for very negative z): over half of an update.
  using Array = Eigen::Array<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Max = Eigen::internal::scalar_max_op<Scalar, Scalar, Eigen::PropagateNaN>;
  using Min = Eigen::internal::scalar_min_op<Scalar, Scalar, Eigen::PropagateNaN>;
  const auto zero = Array::Zero(z.rows(), z.cols());
  a.array() = z.array().binaryExpr(zero, Max()) + (z.array().binaryExpr(zero, Min()).exp() - Scalar(1));
}

template <typename Scalar>
void Elu<Scalar>::backward(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& grad_a,
                           Eigen::Ref<Matrix> grad_z) {
  // ∂L/∂z = ∂L/∂a ⊙ (1 if a > 0 else a + 1) = ∂L/∂a ⊙ (min(a, 0) + 1): the same values, vectorized (see forward)
  using Array = Eigen::Array<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Min = Eigen::internal::scalar_min_op<Scalar, Scalar, Eigen::PropagateNaN>;
  grad_z.array() = grad_a.array() * (a.array().binaryExpr(Array::Zero(a.rows(), a.cols()), Min()) + Scalar(1));
}

template <typename Scalar>
Mlp<Scalar>::Mlp(int input_size, const std::vector<int>& hidden_sizes, int output_size, int max_batch) {
  sizes_.push_back(input_size);
  sizes_.insert(sizes_.end(), hidden_sizes.begin(), hidden_sizes.end());
  sizes_.push_back(output_size);
  for (int size : sizes_) {
    if (size <= 0) {
      throw std::invalid_argument("Mlp: every layer size must be positive, got " + std::to_string(size));
    }
  }
  if (max_batch <= 0) {
    throw std::invalid_argument("Mlp: max_batch must be positive, got " + std::to_string(max_batch));
  }
  Eigen::Index count = 0;
  for (int l = 0; l < layerCount(); ++l) {
    offset_.push_back(count);
    count += Eigen::Index(sizes_[l + 1]) * sizes_[l] + sizes_[l + 1];
  }
  params_ = Vector::Zero(count);
  grads_ = Vector::Zero(count);
  reserve(max_batch);
}

template <typename Scalar>
void Mlp<Scalar>::reserve(int max_batch) {
  SKILLSPACE_CHECK(max_batch > 0, "Mlp: max_batch must be positive");
  max_batch_ = max_batch;
  activations_.resize(sizes_.size());
  for (std::size_t l = 0; l < sizes_.size(); ++l) activations_[l].resize(sizes_[l], max_batch);
  deltas_.resize(layerCount());
  for (int l = 0; l < layerCount(); ++l) deltas_[l].resize(sizes_[l + 1], max_batch);
  grad_input_.resize(inputSize(), max_batch);
  batch_ = 0;
}

template <typename Scalar>
void Mlp<Scalar>::init(std::mt19937_64& rng, Scalar output_scale) {
  for (int l = 0; l < layerCount(); ++l) {
    const int fan_in = sizes_[l];
    const int fan_out = sizes_[l + 1];
    MatrixMap w = weights(l);
    if (l + 1 < layerCount()) {
      // He: W ~ N(0, 2 / fan_in) for the ELU layers
      std::normal_distribution<double> normal(0.0, std::sqrt(2.0 / fan_in));
      for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = Scalar(normal(rng));
    } else {
      // Glorot: W ~ U(−r, r), r = sqrt(6 / (fan_in + fan_out)) for the linear output layer
      const double r = std::sqrt(6.0 / (fan_in + fan_out));
      std::uniform_real_distribution<double> uniform(-r, r);
      for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = Scalar(uniform(rng)) * output_scale;
    }
    bias(l).setZero();
  }
  zeroGrad();
}

template <typename Scalar>
typename Mlp<Scalar>::ConstMatrixMap Mlp<Scalar>::forward(const Eigen::Ref<const Matrix>& input) {
  SKILLSPACE_CHECK(layerCount() > 0, "Mlp: forward on an empty network");
  SKILLSPACE_CHECK(input.rows() == inputSize(), "Mlp: input rows != inputSize()");
  const Eigen::Index n = input.cols();
  if (n > max_batch_) reserve(static_cast<int>(n));
  batch_ = static_cast<int>(n);
  activations_[0].leftCols(n) = input;
  for (int l = 0; l < layerCount(); ++l) {
    auto h_in = activations_[l].leftCols(n);
    auto h_out = activations_[l + 1].leftCols(n);
    // h_{l+1} = W_l h_l + b_l  (b_l broadcast first, the product accumulated onto it: one pass less)
    h_out.colwise() = bias(l);
    tiledProduct<false, false>(h_out, weights(l), h_in, true);
    // h_{l+1} = elu(h_{l+1}) on the hidden layers
    if (l + 1 < layerCount()) Elu<Scalar>::forward(h_out, h_out);
  }
  return ConstMatrixMap(activations_.back().data(), outputSize(), n);
}

template <typename Scalar>
typename Mlp<Scalar>::ConstMatrixMap Mlp<Scalar>::backward(const Eigen::Ref<const Matrix>& grad_output,
                                                           Backprop what) {
  SKILLSPACE_CHECK(batch_ > 0, "Mlp: backward without a forward");
  SKILLSPACE_CHECK(grad_output.rows() == outputSize() && grad_output.cols() == batch_,
                   "Mlp: grad_output must be outputSize() x (last forward's batch)");
  const Eigen::Index n = batch_;
  const bool param_grads = what != Backprop::kInput;
  const bool input_grad = what != Backprop::kParams;
  const int last = layerCount() - 1;
  // δ_{L−1} = ∂L/∂y (the output layer is linear)
  deltas_[last].leftCols(n) = grad_output;
  for (int l = last; l >= 0; --l) {
    auto delta = deltas_[l].leftCols(n);
    auto h_in = activations_[l].leftCols(n);
    if (param_grads) {
      const Eigen::Index w_size = Eigen::Index(sizes_[l + 1]) * sizes_[l];
      MatrixMap grad_w(grads_.data() + offset_[l], sizes_[l + 1], sizes_[l]);
      VectorMap grad_b(grads_.data() + offset_[l] + w_size, sizes_[l + 1]);
      // ∂L/∂W_l += δ_l h_lᵀ,  ∂L/∂b_l += Σ_batch δ_l
      tiledProduct<false, true>(grad_w, delta, h_in, true);
      grad_b.noalias() += delta.rowwise().sum();
    }
    if (l > 0) {
      auto delta_prev = deltas_[l - 1].leftCols(n);
      // δ_{l−1} = (W_lᵀ δ_l) ⊙ elu'(h_l)
      tiledProduct<true, false>(delta_prev, weights(l), delta, false);
      Elu<Scalar>::backward(h_in, delta_prev, delta_prev);
    } else if (input_grad) {
      // ∂L/∂x = W_0ᵀ δ_0
      tiledProduct<true, false>(grad_input_.leftCols(n), weights(0), delta, false);
    }
  }
  return ConstMatrixMap(grad_input_.data(), inputSize(), input_grad ? n : 0);
}

template <typename Scalar>
void Mlp<Scalar>::copyParamsFrom(const Mlp& other) {
  SKILLSPACE_CHECK(sizes_ == other.sizes_, "Mlp: copyParamsFrom a network of other layer sizes");
  params_ = other.params_;
}

template <typename Scalar>
typename Mlp<Scalar>::MatrixMap Mlp<Scalar>::weights(int layer) {
  SKILLSPACE_CHECK(layer >= 0 && layer < layerCount(), "Mlp: layer index out of range");
  return MatrixMap(params_.data() + offset_[layer], sizes_[layer + 1], sizes_[layer]);
}

template <typename Scalar>
typename Mlp<Scalar>::ConstMatrixMap Mlp<Scalar>::weights(int layer) const {
  SKILLSPACE_CHECK(layer >= 0 && layer < layerCount(), "Mlp: layer index out of range");
  return ConstMatrixMap(params_.data() + offset_[layer], sizes_[layer + 1], sizes_[layer]);
}

template <typename Scalar>
typename Mlp<Scalar>::VectorMap Mlp<Scalar>::bias(int layer) {
  SKILLSPACE_CHECK(layer >= 0 && layer < layerCount(), "Mlp: layer index out of range");
  return VectorMap(params_.data() + offset_[layer] + Eigen::Index(sizes_[layer + 1]) * sizes_[layer],
                   sizes_[layer + 1]);
}

template <typename Scalar>
typename Mlp<Scalar>::ConstVectorMap Mlp<Scalar>::bias(int layer) const {
  SKILLSPACE_CHECK(layer >= 0 && layer < layerCount(), "Mlp: layer index out of range");
  return ConstVectorMap(params_.data() + offset_[layer] + Eigen::Index(sizes_[layer + 1]) * sizes_[layer],
                        sizes_[layer + 1]);
}

template <typename Scalar>
typename Mlp<Scalar>::ConstMatrixMap Mlp<Scalar>::weightGrad(int layer) const {
  SKILLSPACE_CHECK(layer >= 0 && layer < layerCount(), "Mlp: layer index out of range");
  return ConstMatrixMap(grads_.data() + offset_[layer], sizes_[layer + 1], sizes_[layer]);
}

template <typename Scalar>
typename Mlp<Scalar>::ConstVectorMap Mlp<Scalar>::biasGrad(int layer) const {
  SKILLSPACE_CHECK(layer >= 0 && layer < layerCount(), "Mlp: layer index out of range");
  return ConstVectorMap(grads_.data() + offset_[layer] + Eigen::Index(sizes_[layer + 1]) * sizes_[layer],
                        sizes_[layer + 1]);
}

template struct Elu<float>;
template struct Elu<double>;
template class Mlp<float>;
template class Mlp<double>;

}  // namespace skillspace::agent
