// Fully connected networks of the paper's appendix A.7.2 (and section 4, eq. 5-6): "two-layer fully
// connected neural networks with exponential linear activations" for the policy π_θ(a|s,z), the critic
// Q_ω(s,a;z,t) and the inference network q_ψ(z|a,s^H), and the plain linear map from one-hot(t) to the
// embedding's distribution parameters p_φ(z|t) (an Mlp with no hidden layer).
//
// Layout: a batch is a column-major matrix with one column per sample (rows = features).
// Every hidden layer is dense + ELU, the output layer is dense and linear:
//   h_0 = x,  h_{l+1} = elu(W_l h_l + b_l)  (hidden),  y = W_{L-1} h_{L-1} + b_{L-1}  (output).
// All weights and biases live in ONE contiguous vector params() (per layer: W_l column-major, then b_l),
// and all gradients in grads() with the same layout, so Adam, checkpoints, target-network copies and
// actor snapshots are a single vector copy.
//
// Buffers: forward() keeps each layer's activations for the next backward(); they are sized for
// maxBatch() columns, and forward/backward allocate nothing at or below that batch size (a larger batch
// grows the buffers once). One forward/backward pair is in flight per object: backward() uses the
// activations of the most recent forward(). Use another Mlp (e.g. a copy) for a second pass in flight.
// Pass matrices, maps or column blocks as inputs; an expression such as `a + b` would be evaluated into a
// temporary (an allocation) by Eigen::Ref.
//
// Scalar: float in production, double for gradient checks (both explicitly instantiated in mlp.cpp).
#pragma once

#include <Eigen/Core>
#include <random>
#include <string>
#include <vector>

namespace skillspace::agent {

// What backward() computes. kInput is for a gradient that only flows *through* a network, e.g. the actor's
// ∂Q/∂a and ∂Q/∂z through the critic, which must not touch the critic's own gradients.
enum class Backprop {
  kParamsAndInput,  // accumulate parameter gradients and return ∂L/∂x
  kParams,          // accumulate parameter gradients only (the returned map is empty)
  kInput,           // return ∂L/∂x only (grads() untouched)
};

// ELU with α = 1 (Clevert et al. 2016), batched and element-wise; in-place use (same memory) is fine.
template <typename Scalar>
struct Elu {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  // a = z if z > 0 else exp(z) − 1
  static void forward(const Eigen::Ref<const Matrix>& z, Eigen::Ref<Matrix> a);
  // ∂L/∂z = ∂L/∂a ⊙ elu'(z), with elu'(z) = 1 if a > 0 else a + 1 (computed from the output a)
  static void backward(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& grad_a,
                       Eigen::Ref<Matrix> grad_z);
};

template <typename Scalar>
class Mlp {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using MatrixMap = Eigen::Map<Matrix>;
  using ConstMatrixMap = Eigen::Map<const Matrix>;
  using VectorMap = Eigen::Map<Vector>;
  using ConstVectorMap = Eigen::Map<const Vector>;

  Mlp() = default;
  // hidden_sizes {} gives a linear map y = W x + b; {100, 100} the paper's policy. Parameters start at 0:
  // call init(). Throws std::invalid_argument on a non-positive size.
  Mlp(int input_size, const std::vector<int>& hidden_sizes, int output_size, int max_batch = 32);

  // He-normal weights N(0, 2/fan_in) for the ELU layers, Glorot-uniform U(±sqrt(6/(fan_in+fan_out))) for
  // the linear output layer, scaled by output_scale (a small value starts a policy head near zero);
  // biases 0. Gradients are zeroed.
  void init(std::mt19937_64& rng, Scalar output_scale = Scalar(1));

  // Resize the activation buffers for batches of up to max_batch columns (allocates; not in a hot loop).
  void reserve(int max_batch);

  // y = f(x) for x of inputSize() rows and n ≤ maxBatch() columns; the map views an internal buffer that
  // stays valid until the next forward().
  ConstMatrixMap forward(const Eigen::Ref<const Matrix>& input);
  // The same without the input copy: write the input into inputBuffer(n) (inputSize() × n, grows the buffers
  // if n > maxBatch()), then forwardBuffered(n). After a forward, inputBuffer(n) views that forward's input (until
  // it is written again).
  MatrixMap inputBuffer(int n);
  ConstMatrixMap forwardBuffered(int n);

  // Backpropagate ∂L/∂y (outputSize() × n, n = the last forward's batch). Parameter gradients are ADDED
  // to grads() (call zeroGrad() first); the returned ∂L/∂x (inputSize() × n) views an internal buffer.
  ConstMatrixMap backward(const Eigen::Ref<const Matrix>& grad_output,
                          Backprop what = Backprop::kParamsAndInput);

  Vector& params() { return params_; }
  const Vector& params() const { return params_; }
  Vector& grads() { return grads_; }
  const Vector& grads() const { return grads_; }
  void zeroGrad() { grads_.setZero(); }
  // Copy the parameters of a network with the same layer sizes (target networks, actor snapshots).
  // Aborts on a shape mismatch (a broken invariant).
  void copyParamsFrom(const Mlp& other);

  // Views of layer l's weights (out × in) and bias (out) inside params() / grads(); l in [0, layerCount()).
  MatrixMap weights(int layer);
  ConstMatrixMap weights(int layer) const;
  VectorMap bias(int layer);
  ConstVectorMap bias(int layer) const;
  ConstMatrixMap weightGrad(int layer) const;
  ConstVectorMap biasGrad(int layer) const;

  int inputSize() const { return sizes_.empty() ? 0 : sizes_.front(); }
  int outputSize() const { return sizes_.empty() ? 0 : sizes_.back(); }
  int layerCount() const { return static_cast<int>(sizes_.size()) - 1; }  // dense layers, output included
  const std::vector<int>& layerSizes() const { return sizes_; }         // {input, hidden..., output}
  int paramCount() const { return static_cast<int>(params_.size()); }
  int maxBatch() const { return max_batch_; }
  int lastBatch() const { return batch_; }

 private:
  std::vector<int> sizes_;           // {input, hidden..., output}
  std::vector<Eigen::Index> offset_; // offset_[l]: start of W_l in params_; b_l follows W_l
  Vector params_;
  Vector grads_;
  std::vector<Matrix> activations_;  // activations_[0] = x, activations_[l+1] = output of layer l
  std::vector<Matrix> deltas_;       // deltas_[l] = ∂L/∂(pre-activation of layer l)
  Matrix grad_input_;
  Vector weights_t_;                 // W_lᵀ for the ∂L/∂x products of the libxsmm path (mlp.cpp, Gemm)
  int max_batch_ = 0;
  int batch_ = 0;
};

// What sets the float networks' rounding in this process: the vector instructions the build was compiled
// for (SKILLSPACE_ARCH: -march=native is the build machine's) and the float GEMM kernels (libxsmm's JIT picks
// them for the CPU it runs on unless the build fixed a target, SKILLSPACE_GEMM_TARGET; LIBXSMM_TARGET
// overrides both; or Eigen's). For example "compiled for AVX2+FMA; float GEMM: libxsmm JIT for hsw, fixed by
// the build". A seed's outputs are bit-identical only between runs with the same string: another CPU under a
// native build is another draw of the run-to-run spread (experiments/RESULTS.md, "The main job on a machine
// without AVX-512"); an x86-64-v3 or x86-64-v4 build rounds alike on every CPU that runs it (docs/DESIGN.md,
// "One rounding on every CPU"). Written into manifest.json as `numerics`.
std::string numericsDescription();

extern template struct Elu<float>;
extern template struct Elu<double>;
extern template class Mlp<float>;
extern template class Mlp<double>;

}  // namespace skillspace::agent
