// Dense + ELU networks of appendix A.7.2 (policy, critic, inference network) and the linear embedding map
// p_φ(z|t); forward and hand-written backward passes. See mlp.h for the layout and buffer rules.
#include "agent/mlp.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "dynamics/core.h"

#if SKILLSPACE_HAVE_LIBXSMM
#include <libxsmm.h>
#endif

// GCC 12 warns about the deliberately undefined source operand of the AVX-512 min/max/convert intrinsics that
// Eigen's packet functions (Pointwise below) expand to: a known false positive.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wuninitialized"
#endif

namespace skillspace::agent {
namespace {

using Index = Eigen::Index;

// Eigen's GEMM packs panels of op(A) (kc × mc) and op(B) (kc × nc) into buffers that live on the stack up
// to EIGEN_STACK_ALLOCATION_LIMIT (128 KB) and on the heap above it. Splitting the product into tiles whose
// panels stay below that keeps forward/backward allocation-free at any layer width and batch size.
// The budget follows the limit (¾ of it; 96 KB at Eigen's default 128 KB), so raising the limit project-wide
// (CMakeLists.txt) gives larger tiles, i.e. fewer and more efficient GEMM calls.
constexpr Index kPanelBudgetBytes = Index(EIGEN_STACK_ALLOCATION_LIMIT) / 4 * 3;
constexpr Index kMaxDepthTile = 256;

// C = op(A) op(B) (or C += ... when accumulate), op = transpose when kTransA / kTransB.
template <bool kTransA, bool kTransB, typename CMat, typename AMat, typename BMat>
void tiledProduct(CMat&& c, const AMat& a, const BMat& b, bool accumulate) {
  using Scalar = typename std::decay_t<CMat>::Scalar;
  const Index m = c.rows(), n = c.cols();
  const Index k = kTransA ? a.rows() : a.cols();
  const Index kb = std::min(k, kMaxDepthTile);
  const Index budget = kPanelBudgetBytes / Index(sizeof(Scalar)) / std::max<Index>(kb, 1);
  const Index tile = std::max<Index>(16, budget - budget % 16);
  if (!accumulate) c.setZero();
  if (m == 0 || n == 0 || k == 0) return;
  for (Index j = 0; j < n; j += tile) {
    const Index nj = std::min(tile, n - j);
    for (Index i = 0; i < m; i += tile) {
      const Index mi = std::min(tile, m - i);
      for (Index p = 0; p < k; p += kb) {
        const Index kp = std::min(kb, k - p);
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

// The three products of a dense layer on contiguous column-major buffers (leading dimension = rows):
//   nn: C (m×n) = A (m×k) B (k×n)          forward W h; ∂L/∂x = Wᵀ δ with A = the transposed copy of W
//   nt: C (m×n) += A (m×k) B (n×k)ᵀ        ∂L/∂W += δ hᵀ
//   tn: C (m×n) = A (k×m)ᵀ B (k×n)         ∂L/∂x = Wᵀ δ
// With libxsmm (SKILLSPACE_HAVE_LIBXSMM, float): its JIT kernels for nn and nt (≈ 1.5× Eigen's GEMM on these
// shapes, agent/README.md "Performance"), and a kernel's result for a column does not depend on the batch
// size. libxsmm has no JIT kernel with a transposed A, so ∂L/∂x runs nn on a transposed copy of W. Eigen is the
// fallback: double (the gradient checks), a build without libxsmm, a shape libxsmm does not generate.
template <typename Scalar>
struct Gemm {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Map = Eigen::Map<Matrix>;
  using ConstMap = Eigen::Map<const Matrix>;
  static void nn(const Scalar* a, const Scalar* b, Scalar* c, Index m, Index n, Index k, bool accumulate) {
    tiledProduct<false, false>(Map(c, m, n), ConstMap(a, m, k), ConstMap(b, k, n), accumulate);
  }
  static void nt(const Scalar* a, const Scalar* b, Scalar* c, Index m, Index n, Index k) {
    tiledProduct<false, true>(Map(c, m, n), ConstMap(a, m, k), ConstMap(b, n, k), true);
  }
  static void tn(const Scalar* a, const Scalar* b, Scalar* c, Index m, Index n, Index k, Scalar* /*scratch*/) {
    tiledProduct<true, false>(Map(c, m, n), ConstMap(a, k, m), ConstMap(b, k, n), false);
  }
};

#if SKILLSPACE_HAVE_LIBXSMM
// libxsmm's first call, once per process. A build configured with SKILLSPACE_GEMM_TARGET (CMakeLists.txt;
// x86-64-v3 builds fix hsw, x86-64-v4 builds skx) sets its kernels' target here, so that they do not follow
// the CPU; the LIBXSMM_TARGET environment variable, which libxsmm_init reads, still overrides it. Returns
// whether the build's target was set (manifest.json's `numerics` says so).
bool initLibxsmm() {
  static std::once_flag once;
  static bool fixed_by_build = false;
  std::call_once(once, [] {
    libxsmm_init();
#ifdef SKILLSPACE_GEMM_TARGET
    if (std::getenv("LIBXSMM_TARGET") == nullptr) {
      libxsmm_set_target_arch(SKILLSPACE_GEMM_TARGET);
      fixed_by_build = true;
    }
#endif
  });
  return fixed_by_build;
}

template <>
struct Gemm<float> {
  using Matrix = Eigen::MatrixXf;
  using Map = Eigen::Map<Matrix>;
  using ConstMap = Eigen::Map<const Matrix>;
  // libxsmm vectorizes along m: below 16 rows (the critic's 1-row output layer) Eigen is faster (README table)
  static constexpr Index kMinRows = 16;
  static libxsmm_smmfunction kernel(Index m, Index n, Index k, bool trans_b, bool accumulate) {
    if (m < kMinRows) return nullptr;
    const libxsmm_blasint mm = libxsmm_blasint(m), nn = libxsmm_blasint(n), kk = libxsmm_blasint(k);
    const libxsmm_blasint lda = mm, ldb = trans_b ? nn : kk, ldc = mm;
    const float alpha = 1, beta = accumulate ? 1.0f : 0.0f;
    const int flags = trans_b ? LIBXSMM_GEMM_FLAG_TRANS_B : LIBXSMM_GEMM_FLAG_NONE;
    return libxsmm_smmdispatch(mm, nn, kk, &lda, &ldb, &ldc, &alpha, &beta, &flags, nullptr);
  }
  static void nn(const float* a, const float* b, float* c, Index m, Index n, Index k, bool accumulate) {
    if (m == 0 || n == 0) return;
    if (k == 0) {
      if (!accumulate) Map(c, m, n).setZero();
      return;
    }
    if (const auto f = kernel(m, n, k, false, accumulate)) f(a, b, c);
    else tiledProduct<false, false>(Map(c, m, n), ConstMap(a, m, k), ConstMap(b, k, n), accumulate);
  }
  static void nt(const float* a, const float* b, float* c, Index m, Index n, Index k) {
    if (m == 0 || n == 0 || k == 0) return;
    if (const auto f = kernel(m, n, k, true, true)) f(a, b, c);
    else tiledProduct<false, true>(Map(c, m, n), ConstMap(a, m, k), ConstMap(b, n, k), true);
  }
  // C (m×n) = A (k×m)ᵀ B (k×n): nn on a transposed copy of A (scratch, m·k floats) when libxsmm takes the shape
  static void tn(const float* a, const float* b, float* c, Index m, Index n, Index k, float* scratch) {
    if (kernel(m, n, k, false, false) != nullptr) {
      libxsmm_otrans(scratch, a, sizeof(float), libxsmm_blasint(k), libxsmm_blasint(m), libxsmm_blasint(k),
                     libxsmm_blasint(m));
      nn(scratch, b, c, m, n, k, false);
    } else {
      tiledProduct<true, false>(Map(c, m, n), ConstMap(a, k, m), ConstMap(b, k, n), false);
    }
  }
};
#endif

// The element-wise passes after a layer's product, one column at a time with Eigen's packet functions (the
// tail of a column through a zero-padded packet, so every element gets the vectorized exp):
//   biasElu:  c = elu(c + b)  (hidden layers; kElu false: c = c + b, the output layer)
//   eluGrad:  g = g ⊙ elu'(z), elu'(z) = min(a, 0) + 1 from the output a = elu(z); and, if grad_b is given,
//             grad_b += Σ_columns g (the next lower layer's bias gradient, in the same pass)
// NaN propagates through both (max/min propagate NaN), so a non-finite update is still detected.
template <typename Scalar>
struct Pointwise {
  using P = typename Eigen::internal::packet_traits<Scalar>::type;
  static constexpr int kWidth = Eigen::internal::unpacket_traits<P>::size;
  static P elu(const P& z) {
    using namespace Eigen::internal;
    const P zero = pset1<P>(Scalar(0));
    return padd(pmax<Eigen::PropagateNaN>(z, zero), psub(pexp(pmin<Eigen::PropagateNaN>(z, zero)), pset1<P>(Scalar(1))));
  }
  static P eluDerivative(const P& a) {
    using namespace Eigen::internal;
    return padd(pmin<Eigen::PropagateNaN>(a, pset1<P>(Scalar(0))), pset1<P>(Scalar(1)));
  }
  // c (rows × cols, column stride ldc) = elu(c + b) or c + b; b may be null (no bias)
  template <bool kElu>
  static void biasElu(Scalar* c, Index ldc, const Scalar* b, Index rows, Index cols) {
    using namespace Eigen::internal;
    alignas(64) Scalar tc[kWidth], tb[kWidth];
    const Index full = rows - rows % kWidth;
    for (Index j = 0; j < cols; ++j) {
      Scalar* col = c + j * ldc;
      for (Index i = 0; i < full; i += kWidth) {
        P z = ploadu<P>(col + i);
        if (b) z = padd(z, ploadu<P>(b + i));
        pstoreu(col + i, kElu ? elu(z) : z);
      }
      if (full == rows) continue;
      for (int t = 0; t < kWidth; ++t) {
        tc[t] = full + t < rows ? col[full + t] : Scalar(0);
        tb[t] = b && full + t < rows ? b[full + t] : Scalar(0);
      }
      const P z = padd(pload<P>(tc), pload<P>(tb));
      pstore(tc, kElu ? elu(z) : z);
      for (Index i = full; i < rows; ++i) col[i] = tc[i - full];
    }
  }
  // g (rows × cols, stride ldg) ⊙= elu'(a) (a: stride lda); grad_b += row sums of the result (if not null)
  static void eluGrad(Scalar* g, Index ldg, const Scalar* a, Index lda, Index rows, Index cols, Scalar* grad_b) {
    using namespace Eigen::internal;
    alignas(64) Scalar tg[kWidth], ta[kWidth], tsum[kWidth];
    const Index full = rows - rows % kWidth;
    for (Index j = 0; j < cols; ++j) {
      Scalar* gc = g + j * ldg;
      const Scalar* ac = a + j * lda;
      for (Index i = 0; i < full; i += kWidth) {
        const P d = pmul(ploadu<P>(gc + i), eluDerivative(ploadu<P>(ac + i)));
        pstoreu(gc + i, d);
        if (grad_b) pstoreu(grad_b + i, padd(ploadu<P>(grad_b + i), d));
      }
      if (full == rows) continue;
      for (int t = 0; t < kWidth; ++t) {
        tg[t] = full + t < rows ? gc[full + t] : Scalar(0);
        ta[t] = full + t < rows ? ac[full + t] : Scalar(0);
        tsum[t] = grad_b && full + t < rows ? grad_b[full + t] : Scalar(0);
      }
      const P d = pmul(pload<P>(tg), eluDerivative(pload<P>(ta)));
      pstore(tg, d);
      pstore(tsum, padd(pload<P>(tsum), d));
      for (Index i = full; i < rows; ++i) {
        gc[i] = tg[i - full];
        if (grad_b) grad_b[i] = tsum[i - full];
      }
    }
  }
};

}  // namespace

template <typename Scalar>
void Elu<Scalar>::forward(const Eigen::Ref<const Matrix>& z, Eigen::Ref<Matrix> a) {
  // a = z if z > 0 else exp(z) − 1, written as max(z, 0) + (exp(min(z, 0)) − 1): the same values (exp(0) − 1 = 0
  // exactly; NaN propagates), but vectorized. Eigen 3.4's select() is coefficient-wise and would call the scalar
  // libm expf per element (with its slow underflow path for very negative z): over half of an update.
  if (a.data() != z.data()) a = z;
  Pointwise<Scalar>::template biasElu<true>(a.data(), a.outerStride(), nullptr, a.rows(), a.cols());
}

template <typename Scalar>
void Elu<Scalar>::backward(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& grad_a,
                           Eigen::Ref<Matrix> grad_z) {
  // ∂L/∂z = ∂L/∂a ⊙ (1 if a > 0 else a + 1) = ∂L/∂a ⊙ (min(a, 0) + 1): the same values, vectorized (see forward)
  if (grad_z.data() != grad_a.data()) grad_z = grad_a;
  Pointwise<Scalar>::eluGrad(grad_z.data(), grad_z.outerStride(), a.data(), a.outerStride(), a.rows(), a.cols(),
                             nullptr);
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
  Eigen::Index largest = 0;
  for (int l = 0; l < layerCount(); ++l) largest = std::max(largest, Eigen::Index(sizes_[l]) * sizes_[l + 1]);
  weights_t_.resize(largest);  // the scratch of Gemm::tn
#if SKILLSPACE_HAVE_LIBXSMM
  initLibxsmm();  // its first call allocates its registry: here, not in a forward
#endif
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
  activations_[0].leftCols(n) = input;
  return forwardBuffered(static_cast<int>(n));
}

template <typename Scalar>
typename Mlp<Scalar>::MatrixMap Mlp<Scalar>::inputBuffer(int n) {
  SKILLSPACE_CHECK(layerCount() > 0 && n >= 0, "Mlp: inputBuffer on an empty network or a negative batch");
  if (n > max_batch_) reserve(n);
  return MatrixMap(activations_[0].data(), inputSize(), n);
}

template <typename Scalar>
typename Mlp<Scalar>::ConstMatrixMap Mlp<Scalar>::forwardBuffered(int n) {
  SKILLSPACE_CHECK(layerCount() > 0 && n >= 0 && n <= max_batch_, "Mlp: forward batch above maxBatch()");
  batch_ = n;
  for (int l = 0; l < layerCount(); ++l) {
    const Eigen::Index in = sizes_[l], out = sizes_[l + 1];
    Scalar* h_out = activations_[l + 1].data();
    // h_{l+1} = elu(W_l h_l + b_l) on the hidden layers, W_l h_l + b_l on the output layer: one product, then
    // one pass for the bias and the activation
    Gemm<Scalar>::nn(params_.data() + offset_[l], activations_[l].data(), h_out, out, n, in, false);
    const Scalar* b = params_.data() + offset_[l] + out * in;
    if (l + 1 < layerCount()) Pointwise<Scalar>::template biasElu<true>(h_out, out, b, out, n);
    else Pointwise<Scalar>::template biasElu<false>(h_out, out, b, out, n);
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
  // δ_{L−1} = ∂L/∂y (the output layer is linear); ∂L/∂b_{L−1} += Σ_batch δ_{L−1}
  deltas_[last].leftCols(n) = grad_output;
  if (param_grads) {
    const Eigen::Index w_size = Eigen::Index(sizes_[last + 1]) * sizes_[last];
    VectorMap(grads_.data() + offset_[last] + w_size, sizes_[last + 1]).noalias() +=
        deltas_[last].leftCols(n).rowwise().sum();
  }
  for (int l = last; l >= 0; --l) {
    const Eigen::Index in = sizes_[l], out = sizes_[l + 1];
    const Scalar* delta = deltas_[l].data();
    const Scalar* w = params_.data() + offset_[l];
    // ∂L/∂W_l += δ_l h_lᵀ  (∂L/∂b_l was added when δ_l was formed)
    if (param_grads) Gemm<Scalar>::nt(delta, activations_[l].data(), grads_.data() + offset_[l], out, in, n);
    if (l == 0 && !input_grad) break;
    // δ_{l−1} = (W_lᵀ δ_l) ⊙ elu'(h_l) with ∂L/∂b_{l−1} += Σ_batch δ_{l−1} in the same pass; ∂L/∂x = W_0ᵀ δ_0
    Scalar* target = l > 0 ? deltas_[l - 1].data() : grad_input_.data();
    Gemm<Scalar>::tn(w, delta, target, in, n, out, weights_t_.data());
    if (l > 0) {
      const Eigen::Index b_prev = offset_[l - 1] + Eigen::Index(sizes_[l]) * sizes_[l - 1];
      Pointwise<Scalar>::eluGrad(target, in, activations_[l].data(), in, in, n,
                                 param_grads ? grads_.data() + b_prev : nullptr);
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

std::string numericsDescription() {
#if defined(__AVX512F__)
  std::string isa = "AVX-512";
#elif defined(__AVX2__)
  std::string isa = "AVX2";
#elif defined(__AVX__)
  std::string isa = "AVX";
#elif defined(__SSE2__)
  std::string isa = "SSE2";
#else
  std::string isa = "no SIMD";
#endif
#if defined(__FMA__)
  isa += "+FMA";
#endif
#if SKILLSPACE_HAVE_LIBXSMM
  // the target is known once libxsmm has read the CPU (and LIBXSMM_TARGET), or the build has set it
  const bool fixed = initLibxsmm();
  return "compiled for " + isa + "; float GEMM: libxsmm JIT for " + libxsmm_get_target_arch() +
         (fixed ? ", fixed by the build" : "");
#else
  return "compiled for " + isa + "; float GEMM: Eigen";
#endif
}

template struct Elu<float>;
template struct Elu<double>;
template class Mlp<float>;
template class Mlp<double>;

}  // namespace skillspace::agent
