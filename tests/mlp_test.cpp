// Tests of the networks of appendix A.7.2 (agent/mlp.h) and of Adam (agent/adam.h): every backward pass
// against central finite differences in double, the flat parameter layout, float vs double, a hand-computed
// Adam step, and that the learner's hot path (forward, backward, Adam, distributions) allocates nothing.
#include <gtest/gtest.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <random>
#include <stdexcept>

#include "agent/adam.h"
#include "agent/distributions.h"
#include "agent/mlp.h"
#include "agent/replay_buffer.h"
#include "agent/skill_learner.h"

// ---- heap-allocation counter: this executable's malloc family forwards to glibc and counts while armed.
// operator new and Eigen's aligned_malloc both end in malloc, so this sees every heap allocation.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__) || !defined(__GLIBC__)
#define SKILLSPACE_COUNT_MALLOC 0
#else
#define SKILLSPACE_COUNT_MALLOC 1
namespace {
std::atomic<bool> g_counting{false};
std::atomic<long> g_allocations{0};
void countAllocation() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* ptr, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void* malloc(std::size_t size) noexcept {
  countAllocation();
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  countAllocation();
  return __libc_calloc(count, size);
}
void* realloc(void* ptr, std::size_t size) noexcept {
  countAllocation();
  return __libc_realloc(ptr, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  countAllocation();
  return __libc_memalign(alignment, size);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  countAllocation();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  countAllocation();
  *out = __libc_memalign(alignment, size);
  return *out ? 0 : ENOMEM;
}
}  // extern "C"
#endif

namespace skillspace::agent {
namespace {

using MatrixD = Eigen::MatrixXd;
using VectorD = Eigen::VectorXd;

// Central differences (f(x + h e_i) − f(x − h e_i)) / 2h of a scalar function of x, perturbing x in place.
template <typename F>
VectorD centralDifferences(F f, Eigen::Ref<VectorD> x, double h = 1e-6) {
  VectorD grad(x.size());
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double saved = x(i);
    x(i) = saved + h;
    const double plus = f();
    x(i) = saved - h;
    const double minus = f();
    x(i) = saved;
    grad(i) = (plus - minus) / (2 * h);
  }
  return grad;
}

// ‖a − b‖ / max(‖a‖, ‖b‖) ≤ 1e-5, and every entry within 1e-5 of the larger magnitude (floor 1e-3).
void expectGradientsClose(const VectorD& analytic, const VectorD& numeric, double tol = 1e-5) {
  ASSERT_EQ(analytic.size(), numeric.size());
  const double scale = std::max({analytic.norm(), numeric.norm(), 1e-12});
  EXPECT_LE((analytic - numeric).norm() / scale, tol) << "analytic:\n"
                                                       << analytic.transpose() << "\nnumeric:\n"
                                                       << numeric.transpose();
  for (Eigen::Index i = 0; i < analytic.size(); ++i) {
    const double floor = std::max({std::abs(analytic(i)), std::abs(numeric(i)), 1e-3});
    EXPECT_LE(std::abs(analytic(i) - numeric(i)) / floor, tol) << "entry " << i;
  }
}

VectorD flatten(const MatrixD& m) { return Eigen::Map<const VectorD>(m.data(), m.size()); }

MatrixD randomMatrix(Eigen::Index rows, Eigen::Index cols, std::mt19937_64& rng, double scale = 1.0) {
  std::normal_distribution<double> normal(0.0, scale);
  MatrixD m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = normal(rng);
  return m;
}

// L = Σ C ⊙ f(x): ∂L/∂y = C.
double weightedOutputSum(Mlp<double>& net, const MatrixD& x, const MatrixD& c) {
  return (net.forward(x).array() * c.array()).sum();
}

// Parameter and input gradients of L = Σ C ⊙ f(x) against central differences.
void checkMlpGradients(const std::vector<int>& hidden, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const int input_size = 4, output_size = 3, batch = 5;
  Mlp<double> net(input_size, hidden, output_size, batch);
  net.init(rng);
  net.params() += 0.1 * randomMatrix(net.paramCount(), 1, rng);  // non-zero biases
  MatrixD x = randomMatrix(input_size, batch, rng);
  const MatrixD c = randomMatrix(output_size, batch, rng);

  net.zeroGrad();
  net.forward(x);
  const MatrixD grad_x = net.backward(c);
  const VectorD grad_params = net.grads();

  const VectorD numeric_params =
      centralDifferences([&] { return weightedOutputSum(net, x, c); }, net.params());
  VectorD x_flat = flatten(x);
  const VectorD numeric_x = centralDifferences(
      [&] { return weightedOutputSum(net, Eigen::Map<MatrixD>(x_flat.data(), input_size, batch), c); },
      x_flat);
  {
    SCOPED_TRACE("parameter gradient");
    expectGradientsClose(grad_params, numeric_params);
  }
  {
    SCOPED_TRACE("input gradient");
    expectGradientsClose(flatten(grad_x), numeric_x);
  }
}

TEST(Numerics, NamesTheInstructionsTheBuildWasCompiledForAndItsGemmKernels) {
  // This test is compiled with the library's flags (-march is a public option), so it sees the library's macros.
  bool avx512 = false, avx2 = false, fma = false;
#ifdef __AVX512F__
  avx512 = true;
#endif
#ifdef __AVX2__
  avx2 = true;
#endif
#ifdef __FMA__
  fma = true;
#endif
  const std::string d = skillspace::agent::numericsDescription();
  const std::string lead = "compiled for ", mid = "; float GEMM: ";
  ASSERT_EQ(d.rfind(lead, 0), 0u) << d;
  const auto at = d.find(mid);
  ASSERT_NE(at, std::string::npos) << d;
  std::string isa = d.substr(lead.size(), at - lead.size());
  const bool plus_fma = isa.size() > 4 && isa.substr(isa.size() - 4) == "+FMA";
  EXPECT_EQ(plus_fma, fma) << d;
  if (plus_fma) isa.resize(isa.size() - 4);
  EXPECT_EQ(isa == "AVX-512", avx512) << d;         // the widest the compiler was allowed
  EXPECT_EQ(isa == "AVX2", avx2 && !avx512) << d;
  const std::string gemm = d.substr(at + mid.size()), jit = "libxsmm JIT for ";
  // Eigen's kernels, or libxsmm's with the target it chose named.
  EXPECT_TRUE(gemm == "Eigen" || (gemm.rfind(jit, 0) == 0 && gemm.size() > jit.size())) << d;
  EXPECT_EQ(skillspace::agent::numericsDescription(), d);  // the same for the whole process
}

TEST(Elu, IsTheIdentityForPositiveInputsAndExpMinusOneOtherwise) {
  MatrixD z(1, 4);
  z << 2.0, 0.5, -1.0, -30.0;
  MatrixD a(1, 4);
  Elu<double>::forward(z, a);
  EXPECT_DOUBLE_EQ(a(0, 0), 2.0);
  EXPECT_DOUBLE_EQ(a(0, 1), 0.5);
  EXPECT_NEAR(a(0, 2), std::exp(-1.0) - 1.0, 1e-15);
  EXPECT_NEAR(a(0, 3), -1.0, 1e-12);
}

TEST(Elu, BackwardMatchesCentralFiniteDifferences) {
  std::mt19937_64 rng(1);
  MatrixD z = randomMatrix(6, 7, rng, 2.0);
  const MatrixD c = randomMatrix(6, 7, rng);
  MatrixD a(6, 7), grad_z(6, 7);
  Elu<double>::forward(z, a);
  Elu<double>::backward(a, c, grad_z);
  VectorD z_flat = flatten(z);
  const VectorD numeric = centralDifferences(
      [&] {
        MatrixD out(6, 7);
        Elu<double>::forward(Eigen::Map<MatrixD>(z_flat.data(), 6, 7), out);
        return (out.array() * c.array()).sum();
      },
      z_flat);
  expectGradientsClose(flatten(grad_z), numeric);
}

TEST(DenseLayer, BackwardMatchesCentralFiniteDifferences) { checkMlpGradients({}, 2); }

TEST(Mlp, BackwardMatchesCentralFiniteDifferencesForParametersAndInput) { checkMlpGradients({6, 5}, 3); }

TEST(Mlp, BackwardMatchesCentralFiniteDifferencesWithOneHiddenLayer) { checkMlpGradients({8}, 4); }

TEST(Mlp, InputOnlyBackpropLeavesParameterGradientsUntouched) {
  std::mt19937_64 rng(5);
  Mlp<double> net(3, {4, 4}, 2, 6);
  net.init(rng);
  const MatrixD x = randomMatrix(3, 6, rng);
  const MatrixD c = randomMatrix(2, 6, rng);
  net.zeroGrad();
  net.forward(x);
  const MatrixD full_input_grad = net.backward(c, Backprop::kParamsAndInput);
  const VectorD full_param_grad = net.grads();

  net.zeroGrad();
  net.forward(x);
  const MatrixD input_only = net.backward(c, Backprop::kInput);
  EXPECT_EQ(net.grads().cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((input_only - full_input_grad).cwiseAbs().maxCoeff(), 0.0);

  net.forward(x);
  const auto params_only = net.backward(c, Backprop::kParams);
  EXPECT_EQ(params_only.cols(), 0);
  EXPECT_EQ((net.grads() - full_param_grad).cwiseAbs().maxCoeff(), 0.0);
}

TEST(Mlp, BackwardAccumulatesGradientsUntilZeroGrad) {
  std::mt19937_64 rng(6);
  Mlp<double> net(3, {5}, 2, 4);
  net.init(rng);
  const MatrixD x = randomMatrix(3, 4, rng);
  const MatrixD c = randomMatrix(2, 4, rng);
  net.zeroGrad();
  net.forward(x);
  net.backward(c);
  const VectorD once = net.grads();
  ASSERT_GT(once.norm(), 0.0);
  net.forward(x);
  net.backward(c);
  EXPECT_LE((net.grads() - 2.0 * once).norm(), 1e-12 * once.norm());
  net.zeroGrad();
  EXPECT_EQ(net.grads().norm(), 0.0);
}

TEST(Mlp, LinearMapOfAOneHotTaskSelectsAWeightColumnPlusTheBias) {
  std::mt19937_64 rng(7);
  Mlp<double> embedding(4, {}, 6, 4);  // p_φ(z|t): one-hot(t) ↦ [μ, log σ]
  embedding.init(rng);
  embedding.bias(0).setLinSpaced(6, -1.0, 1.0);
  const MatrixD one_hot = MatrixD::Identity(4, 4);
  const MatrixD y = embedding.forward(one_hot);
  for (int t = 0; t < 4; ++t) {
    const VectorD expected = embedding.weights(0).col(t) + embedding.bias(0);
    EXPECT_LE((y.col(t) - expected).norm(), 1e-15);
  }
}

TEST(Mlp, WeightAndBiasViewsAliasOneFlatParameterVector) {
  Mlp<double> net(3, {4}, 2, 1);
  EXPECT_EQ(net.paramCount(), 4 * 3 + 4 + 2 * 4 + 2);
  EXPECT_EQ(net.layerCount(), 2);
  net.params().setLinSpaced(net.paramCount(), 0.0, net.paramCount() - 1.0);
  EXPECT_EQ(net.weights(0)(0, 0), 0.0);
  EXPECT_EQ(net.weights(0)(1, 0), 1.0);  // column-major
  EXPECT_EQ(net.weights(0)(0, 1), 4.0);
  EXPECT_EQ(net.bias(0)(0), 12.0);
  EXPECT_EQ(net.weights(1)(0, 0), 16.0);
  EXPECT_EQ(net.bias(1)(1), 25.0);
  net.weights(1)(1, 3) = -7.0;
  EXPECT_EQ(net.params()(16 + 7), -7.0);
}

TEST(Mlp, CopyParamsFromReproducesTheForwardPass) {
  std::mt19937_64 rng(8);
  Mlp<double> source(5, {7, 7}, 3, 4);
  Mlp<double> target(5, {7, 7}, 3, 4);
  source.init(rng);
  target.init(rng);
  const MatrixD x = randomMatrix(5, 4, rng);
  const MatrixD y_source = source.forward(x);
  EXPECT_GT((MatrixD(target.forward(x)) - y_source).norm(), 1e-3);
  target.copyParamsFrom(source);
  EXPECT_EQ((MatrixD(target.forward(x)) - y_source).norm(), 0.0);
}

TEST(Mlp, InitIsDeterministicPerSeedWithHeScaledHiddenWeightsAndZeroBiases) {
  std::mt19937_64 rng_a(9), rng_b(9), rng_c(10);
  Mlp<double> a(200, {400, 50}, 3, 1), b(200, {400, 50}, 3, 1), c(200, {400, 50}, 3, 1);
  a.init(rng_a);
  b.init(rng_b);
  c.init(rng_c);
  EXPECT_EQ((a.params() - b.params()).norm(), 0.0);
  EXPECT_GT((a.params() - c.params()).norm(), 1.0);
  // He: std of W_0 is sqrt(2/200) = 0.1; 80,000 samples give a relative standard error of 0.25%.
  const auto w0 = a.weights(0);
  const double std0 = std::sqrt(w0.squaredNorm() / double(w0.size()));
  EXPECT_NEAR(std0, 0.1, 0.1 * 0.01);
  const auto w1 = a.weights(1);
  EXPECT_NEAR(std::sqrt(w1.squaredNorm() / double(w1.size())), std::sqrt(2.0 / 400.0), 0.02 * std::sqrt(2.0 / 400.0));
  // Glorot-uniform output layer: |W| ≤ sqrt(6/(50 + 3))
  EXPECT_LE(a.weights(2).cwiseAbs().maxCoeff(), std::sqrt(6.0 / 53.0));
  for (int l = 0; l < a.layerCount(); ++l) EXPECT_EQ(a.bias(l).norm(), 0.0);
}

TEST(Mlp, FloatAndDoubleGiveTheSameForwardToFloatTolerance) {
  std::mt19937_64 rng(11);
  Mlp<double> net_d(34 + 3, {100, 100}, 18, 32);
  net_d.init(rng);
  Mlp<float> net_f(34 + 3, {100, 100}, 18, 32);
  net_f.params() = net_d.params().cast<float>();
  const MatrixD x = randomMatrix(37, 32, rng);
  const MatrixD y_d = net_d.forward(x);
  const Eigen::MatrixXf y_f = net_f.forward(x.cast<float>());
  const double scale = y_d.cwiseAbs().maxCoeff();
  EXPECT_LE((y_f.cast<double>() - y_d).cwiseAbs().maxCoeff(), 1e-5 * std::max(scale, 1.0));
  EXPECT_GT(scale, 0.1);  // not a trivial comparison of zeros
}

// The float networks run other products than double (libxsmm's kernels when the build has it, with ∂L/∂x on a
// transposed copy of W; Eigen otherwise): forward, parameter and input gradients must agree with the double
// network to float tolerance, for non-square layers, a 1-row output (below libxsmm's 16-row limit), an 18-row
// output and batches that are not multiples of the packet size.
TEST(Mlp, FloatBackwardMatchesDoubleForParametersAndInput) {
  std::mt19937_64 rng(16);
  for (const int out : {1, 18}) {
    for (const int batch : {256, 7}) {
      Mlp<double> net_d(50, {200, 120}, out, batch);
      net_d.init(rng);
      net_d.params() += 0.05 * randomMatrix(net_d.paramCount(), 1, rng);
      Mlp<float> net_f(50, {200, 120}, out, batch);
      net_f.params() = net_d.params().cast<float>();
      const MatrixD x = randomMatrix(50, batch, rng);
      const MatrixD c = randomMatrix(out, batch, rng);
      const MatrixD y_d = net_d.forward(x);
      const MatrixD gx_d = net_d.backward(c);
      const Eigen::MatrixXf y_f = net_f.forward(x.cast<float>());
      const Eigen::MatrixXf gx_f = net_f.backward(c.cast<float>());
      const auto close = [](const auto& f, const MatrixD& d) {
        return (f.template cast<double>() - d).cwiseAbs().maxCoeff() <= 1e-4 * std::max(1.0, d.cwiseAbs().maxCoeff());
      };
      EXPECT_TRUE(close(y_f, y_d)) << "forward, out " << out << ", batch " << batch;
      EXPECT_TRUE(close(gx_f, gx_d)) << "input gradient, out " << out << ", batch " << batch;
      EXPECT_TRUE(close(net_f.grads(), MatrixD(net_d.grads()))) << "parameter gradients, out " << out << ", batch " << batch;
      EXPECT_GT(gx_d.cwiseAbs().maxCoeff(), 1e-3);
    }
  }
}

TEST(Mlp, BatchLargerThanReservedGrowsAndEachColumnIsComputedIndependently) {
  std::mt19937_64 rng(12);
  Mlp<double> net(3, {6, 6}, 2, 2);
  net.init(rng);
  const MatrixD x = randomMatrix(3, 9, rng);
  const MatrixD y = net.forward(x);
  EXPECT_EQ(net.maxBatch(), 9);
  for (int j = 0; j < 9; ++j) {
    const MatrixD y_j = net.forward(x.col(j));
    EXPECT_LE((y_j - y.col(j)).norm(), 1e-14);
  }
}

// Wide layers and a large batch are split into tiles (several row, column and depth tiles in double);
// the result must equal the plain Eigen expressions of forward and backward.
TEST(Mlp, TiledProductsOfWideLayersEqualPlainEigenProducts) {
  std::mt19937_64 rng(15);
  const int in = 300, hidden = 130, out = 70, batch = 200;
  Mlp<double> net(in, {hidden}, out, batch);
  net.init(rng);
  net.params() += 0.1 * randomMatrix(net.paramCount(), 1, rng);
  const MatrixD x = randomMatrix(in, batch, rng);
  const MatrixD c = randomMatrix(out, batch, rng);
  net.zeroGrad();
  const MatrixD y = net.forward(x);
  const MatrixD grad_x = net.backward(c);

  const MatrixD w0 = net.weights(0), w1 = net.weights(1);
  const MatrixD pre = (w0 * x).colwise() + VectorD(net.bias(0));
  const MatrixD h = (pre.array() > 0).select(pre, pre.array().exp() - 1.0);
  const MatrixD y_plain = (w1 * h).colwise() + VectorD(net.bias(1));
  const MatrixD delta0 = ((w1.transpose() * c).array() * (pre.array() > 0).select(1.0, pre.array().exp())).matrix();
  EXPECT_LE((y - y_plain).norm(), 1e-12 * y_plain.norm());
  EXPECT_LE((MatrixD(net.weightGrad(1)) - c * h.transpose()).norm(), 1e-12 * (c * h.transpose()).norm());
  EXPECT_LE((MatrixD(net.weightGrad(0)) - delta0 * x.transpose()).norm(), 1e-12 * (delta0 * x.transpose()).norm());
  EXPECT_LE((VectorD(net.biasGrad(0)) - delta0.rowwise().sum()).norm(), 1e-12 * delta0.rowwise().sum().norm());
  EXPECT_LE((grad_x - w0.transpose() * delta0).norm(), 1e-12 * (w0.transpose() * delta0).norm());
}

TEST(Mlp, RejectsNonPositiveLayerSizes) {
  EXPECT_THROW(Mlp<float>(0, {100}, 3), std::invalid_argument);
  EXPECT_THROW(Mlp<float>(3, {100, 0}, 3), std::invalid_argument);
  EXPECT_THROW(Mlp<float>(3, {100}, 3, 0), std::invalid_argument);
}

// The paper's sizes (A.7.2): policy 100-100 on [s, z], critic 200-200 on [s, a, z, one-hot t], linear
// embedding; batch 32 sequences × 8 steps = 256 columns. Forward, backward, Adam and the distribution
// functions must not touch the heap at (and below) the reserved batch, from the first call on.
TEST(HotPath, ForwardBackwardAdamAndDistributionsAllocateNothingUpToTheReservedBatch) {
#if !SKILLSPACE_COUNT_MALLOC
  GTEST_SKIP() << "malloc counting is off under sanitizers";
#else
  using MatrixF = Eigen::MatrixXf;
  using RowF = Eigen::RowVectorXf;
  const int max_batch = 256, s = 34, a = 9, d_z = 3, tasks = 3;
  std::mt19937_64 rng(13);
  Mlp<float> policy(s + d_z, {100, 100}, 2 * a, max_batch);
  Mlp<float> critic(s + a + d_z + tasks, {200, 200}, 1, max_batch);
  Mlp<float> embedding(tasks, {}, 2 * d_z, max_batch);
  policy.init(rng);
  critic.init(rng);
  embedding.init(rng);
  Adam<float> policy_adam(policy.paramCount()), critic_adam(critic.paramCount());
  MatrixF policy_in = MatrixF::Random(s + d_z, max_batch);
  MatrixF critic_in = MatrixF::Random(s + a + d_z + tasks, max_batch);
  MatrixF one_hot = MatrixF::Identity(tasks, max_batch);
  MatrixF grad_q = MatrixF::Ones(1, max_batch);
  MatrixF eps(a, max_batch), act(a, max_batch), log_std(a, max_batch), grad_mu(a, max_batch),
      grad_log_std(a, max_batch), grad_act(a, max_batch), grad_head(2 * a, max_batch);
  MatrixF noise(d_z, max_batch), z_soft(d_z, max_batch), z_hard(d_z, max_batch), grad_logits(d_z, max_batch);
  RowF log_p(max_batch), h(max_batch), kl(max_batch), ones = RowF::Ones(max_batch);

  for (int batch : {max_batch, 100, 1}) {
    g_allocations = 0;
    g_counting = true;
    const auto cols = [batch](auto& m) { return m.leftCols(batch); };
    // policy head [μ, log σ] → reparameterized action, log-density, entropy
    const auto head = policy.forward(cols(policy_in));
    Clamp<float>::forward(head.bottomRows(a), -5.0f, 0.0f, cols(log_std));
    DiagGaussian<float>::sampleNoise(rng, cols(eps));
    DiagGaussian<float>::sample(head.topRows(a), cols(log_std), cols(eps), cols(act));
    DiagGaussian<float>::logDensity(cols(act), head.topRows(a), cols(log_std), log_p.head(batch));
    DiagGaussian<float>::entropy(cols(log_std), h.head(batch));
    DiagGaussian<float>::kl(head.topRows(a), cols(log_std), head.topRows(a), cols(log_std), kl.head(batch));
    // critic: parameter gradients, then the input gradient alone
    critic.forward(cols(critic_in));
    critic.zeroGrad();
    const auto grad_in = critic.backward(cols(grad_q));
    critic.backward(cols(grad_q), Backprop::kInput);
    cols(grad_act) = grad_in.topRows(a);
    cols(grad_mu).setZero();
    cols(grad_log_std).setZero();
    DiagGaussian<float>::sampleBackward(cols(log_std), cols(eps), cols(grad_act), cols(grad_mu),
                                        cols(grad_log_std));
    DiagGaussian<float>::logDensityBackward(cols(act), head.topRows(a), cols(log_std), ones.head(batch),
                                            cols(grad_act), cols(grad_mu), cols(grad_log_std));
    DiagGaussian<float>::entropyBackward(ones.head(batch), cols(grad_log_std));
    DiagGaussian<float>::klBackward(head.topRows(a), cols(log_std), head.topRows(a), cols(log_std),
                                    ones.head(batch), cols(grad_mu), cols(grad_log_std), cols(grad_mu),
                                    cols(grad_log_std));
    cols(grad_head).topRows(a) = cols(grad_mu);
    cols(grad_head).bottomRows(a).setZero();
    Clamp<float>::backward(head.bottomRows(a), -5.0f, 0.0f, cols(grad_log_std),
                           cols(grad_head).bottomRows(a));
    policy.zeroGrad();
    policy.backward(cols(grad_head));
    // Bernoulli embedding path
    const auto embedding_out = embedding.forward(cols(one_hot));
    const auto logits = embedding_out.topRows(d_z);
    Bernoulli<float>::sampleNoise(rng, cols(noise));
    Bernoulli<float>::relaxedSample(logits, cols(noise), 0.5f, cols(z_soft), cols(z_hard));
    Bernoulli<float>::logPmf(cols(z_hard), logits, log_p.head(batch));
    Bernoulli<float>::entropy(logits, h.head(batch));
    Bernoulli<float>::kl(logits, logits, kl.head(batch));
    cols(grad_logits).setZero();
    Bernoulli<float>::relaxedSampleBackward(cols(z_soft), 0.5f, cols(z_soft), cols(grad_logits));
    Bernoulli<float>::logPmfBackward(cols(z_hard), logits, ones.head(batch), cols(grad_logits));
    Bernoulli<float>::entropyBackward(logits, ones.head(batch), cols(grad_logits));
    Bernoulli<float>::klBackward(logits, logits, ones.head(batch), cols(grad_logits), cols(grad_logits));
    // Adam and a target-network style copy
    policy_adam.step(policy.params(), policy.grads());
    critic_adam.step(critic.params(), critic.grads());
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0) << "heap allocations at batch " << batch;
  }
  // The counter is live: an Eigen temporary is seen.
  g_allocations = 0;
  g_counting = true;
  const MatrixF temporary = policy_in * 2.0f;
  g_counting = false;
  EXPECT_GE(g_allocations.load(), 1);
  EXPECT_EQ(temporary.cols(), max_batch);
#endif
}

// The whole learner update (noise, r̂, targets, critic, actor, inference, every Adam step, the target copy)
// allocates nothing after its first call at a batch shape, at the paper's sizes: Gaussian and Bernoulli
// embeddings, and actor_z = replay (two actor passes).
TEST(HotPath, TheWholeSkillLearnerUpdateAllocatesNothingAfterTheFirst) {
#if !SKILLSPACE_COUNT_MALLOC
  GTEST_SKIP() << "malloc counting is off under sanitizers";
#else
  dynamics::EnvSpec spec;  // the paper's sizes: observation 34, action 9 in [-1, 1], 4 tasks
  spec.observation_size = 34, spec.action_size = 9, spec.task_count = 4, spec.horizon = 50;
  spec.action_high = Eigen::VectorXd::Ones(9);
  spec.action_low = -spec.action_high;
  for (const bool bernoulli : {false, true}) {
    for (const bool replay_z : {false, true}) {
      LearnerConfig config;
      config.embedding.family = bernoulli ? Family::kBernoulli : Family::kGaussian;
      config.actor_z = replay_z ? ActorZ::kReplay : ActorZ::kFresh;
      config.prior_kl = 1;
      config.inference_reward = InferenceReward::kMutualInformation;
      config.critic.target_period = 2;  // the target copy happens inside the counted updates
      SkillLearner learner(spec, config, 3);
      ReplayBuffer replay(34, 9, 3);
      Rng rng(4);
      std::normal_distribution<float> normal(0, 1);
      for (int e = 0; e < 8; ++e) {
        Episode ep;
        ep.task = e % 4;
        ep.observations = Eigen::MatrixXf::NullaryExpr(34, 50, [&] { return normal(rng); });
        ep.actions = Eigen::MatrixXf::NullaryExpr(9, 50, [&] { return normal(rng); });
        ep.rewards = Eigen::VectorXf::NullaryExpr(50, [&] { return normal(rng); });
        ep.log_b_u = Eigen::VectorXf::Constant(50, -5.0f);
        ep.z = bernoulli ? Eigen::MatrixXf(Eigen::MatrixXf::Ones(3, 1)) : Eigen::MatrixXf::NullaryExpr(3, 1, [&] { return normal(rng); });
        ep.log_b_z = Eigen::VectorXf::Constant(1, -2.0f);
        ep.final_observation = Eigen::VectorXf::NullaryExpr(34, [&] { return normal(rng); });
        replay.add(std::move(ep));
      }
      ReplayBatch batch;
      replay.sample(32, 8, 3, rng, batch);
      learner.update(batch);  // the first update at this shape sizes the work buffers
      for (int i = 0; i < 3; ++i) {
        replay.sample(32, 8, 3, rng, batch);
        g_allocations = 0;
        g_counting = true;
        const UpdateStats stats = learner.update(batch);
        g_counting = false;
        EXPECT_EQ(g_allocations.load(), 0) << "bernoulli " << bernoulli << ", actor_z replay " << replay_z;
        EXPECT_FALSE(stats.skipped);
      }
      EXPECT_EQ(learner.updates(), 4);
    }
  }
#endif
}

// ---------------------------------------------------------------------------------------------- Adam

TEST(Adam, FirstTwoStepsMatchAHandComputedUpdate) {
  AdamConfig config;
  config.learning_rate = 0.1;
  Adam<double> adam(2, config);
  VectorD params(2);
  params << 1.0, -2.0;
  VectorD grads(2);
  grads << 0.5, 0.0;
  adam.step(params, grads);
  // m = 0.05, v = 0.00025, m̂ = 0.5, v̂ = 0.25: θ = 1 − 0.1 · 0.5 / (0.5 + 1e-8)
  EXPECT_NEAR(adam.m()(0), 0.05, 1e-15);
  EXPECT_NEAR(adam.v()(0), 0.00025, 1e-17);
  EXPECT_NEAR(params(0), 0.900000002, 1e-12);
  EXPECT_EQ(params(1), -2.0);  // a zero gradient does not move: 0 / (0 + ε)
  grads << -0.2, 0.0;
  adam.step(params, grads);
  // m = 0.025, v = 0.00028975, m̂ = 0.025/0.19, v̂ = 0.00028975/0.001999
  EXPECT_NEAR(adam.m()(0), 0.025, 1e-15);
  EXPECT_NEAR(adam.v()(0), 0.00028975, 1e-16);
  EXPECT_NEAR(params(0), 0.8654394181165108, 1e-12);
  EXPECT_EQ(adam.stepCount(), 2);
}

TEST(Adam, DefaultsAreThePapersLearningRateAndTheUsualBetas) {
  const AdamConfig config;
  EXPECT_EQ(config.learning_rate, 1e-4);
  EXPECT_EQ(config.beta1, 0.9);
  EXPECT_EQ(config.beta2, 0.999);
  EXPECT_EQ(config.epsilon, 1e-8);
  // first step moves every coordinate by lr against the gradient's sign
  Adam<double> adam(3);
  VectorD params = VectorD::Zero(3), grads(3);
  grads << 3.0, -0.01, 100.0;
  adam.step(params, grads);
  EXPECT_NEAR(params(0), -1e-4, 1e-11);
  EXPECT_NEAR(params(1), 1e-4, 1e-9);
  EXPECT_NEAR(params(2), -1e-4, 1e-11);
}

TEST(Adam, RestoredStateContinuesIdentically) {
  std::mt19937_64 rng(14);
  Adam<double> original(5);
  VectorD params = randomMatrix(5, 1, rng);
  for (int i = 0; i < 3; ++i) original.step(params, randomMatrix(5, 1, rng));
  Adam<double> restored(5);
  restored.setState(original.m(), original.v(), original.stepCount());
  VectorD params_restored = params;
  const VectorD g = randomMatrix(5, 1, rng);
  original.step(params, g);
  restored.step(params_restored, g);
  EXPECT_EQ((params - params_restored).norm(), 0.0);
  restored.reset();
  EXPECT_EQ(restored.stepCount(), 0);
  EXPECT_EQ(restored.m().norm(), 0.0);
}

TEST(Adam, MinimizesAQuadratic) {
  AdamConfig config;
  config.learning_rate = 0.05;
  Adam<double> adam(3, config);
  VectorD target(3), params = VectorD::Zero(3);
  target << 1.0, -2.0, 0.5;
  for (int i = 0; i < 2000; ++i) adam.step(params, 2.0 * (params - target));  // ∇‖θ − θ*‖²
  EXPECT_LE((params - target).norm(), 1e-3);
}

TEST(AdamConfig, ValidateRejectsOutOfRangeValuesNamingTheKey) {
  AdamConfig config;
  config.beta1 = 1.0;
  try {
    config.validate();
    FAIL() << "beta1 = 1 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("adam.beta1"), std::string::npos) << e.what();
  }
  config = AdamConfig{};
  config.learning_rate = 0.0;
  EXPECT_THROW(config.validate(), std::invalid_argument);
  config = AdamConfig{};
  config.epsilon = -1.0;
  EXPECT_THROW(Adam<float>(3, config), std::invalid_argument);
}

}  // namespace
}  // namespace skillspace::agent
