#include <pcl_wgicp/core/weight_network.h>

#include <omp.h>

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <type_traits>

namespace pcl_wgicp
{
namespace core
{

namespace
{

constexpr int kMaxLayerSize = 1 << 16;
constexpr Eigen::Index kMaxParameters = Eigen::Index(1) << 28;

/** Standard normal numbers from std::mt19937 alone (std::normal_distribution is
 * implementation-defined, so it would not give the same network everywhere). */
class PortableNormal
{
public:
  explicit PortableNormal(std::uint32_t seed) : engine_(seed) {}

  double operator()()
  {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    // Uniforms in (0, 1): never 0, so the logarithm is finite.
    const double u1 = (static_cast<double>(engine_()) + 0.5) / 4294967296.0;
    const double u2 = (static_cast<double>(engine_()) + 0.5) / 4294967296.0;
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 2.0 * 3.14159265358979323846 * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

private:
  std::mt19937 engine_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

/** Columns [s, s + len) of block b of n points. */
struct BlockRange {
  Eigen::Index start;
  Eigen::Index size;
};

inline BlockRange
blockRange(Eigen::Index b, Eigen::Index block_size, Eigen::Index n)
{
  const Eigen::Index s = b * block_size;
  return { s, std::min(block_size, n - s) };
}

// ---------------------------------------------------------------- products
//
// Every layer is C = A op(B) (+ bias), A with contiguous columns. In float and on
// CPUs with AVX-512 this runs a register-blocked kernel compiled for AVX-512 alone
// (the rest of the library keeps the baseline ISA that PCL's binaries use, so no
// Eigen type changes layout); elsewhere, and in double, it is Eigen's GEMM.

#if defined(__GNUC__) && (defined(__x86_64__) || defined(__i386__))
#define PCL_WGICP_HAVE_AVX512_KERNEL 1
#endif

#ifdef PCL_WGICP_HAVE_AVX512_KERNEL
bool
cpuHasAvx512()
{
  static const bool has = __builtin_cpu_supports("avx512f");
  return has;
}

/** C[:, j] = sum_p A[:, p] B(p, j) (+ bias) for an m-row tile of MV 16-float vectors
 * (the last one masked) and NR columns. B(p, j) = B[p * b_rs + j * b_cs]. */
template <int MV, int NR>
__attribute__((target("avx512f"))) inline void
tileAvx512(int k,
           const float* A,
           int lda,
           const float* B,
           int b_rs,
           int b_cs,
           const float* bias,
           float* C,
           int ldc,
           __mmask16 last)
{
  __m512 acc[NR][MV];
  _Pragma("GCC unroll 16") for (int v = 0; v < MV; ++v)
  {
    const __mmask16 mask = v + 1 == MV ? last : __mmask16(0xffff);
    const __m512 init
        = bias ? _mm512_maskz_loadu_ps(mask, bias + 16 * v) : _mm512_setzero_ps();
    _Pragma("GCC unroll 16") for (int j = 0; j < NR; ++j) acc[j][v] = init;
  }
  for (int p = 0; p < k; ++p) {
    __m512 a[MV];
    _Pragma("GCC unroll 16") for (int v = 0; v < MV; ++v) a[v]
        = v + 1 == MV ? _mm512_maskz_loadu_ps(last, A + p * lda + 16 * v)
                      : _mm512_loadu_ps(A + p * lda + 16 * v);
    _Pragma("GCC unroll 16") for (int j = 0; j < NR; ++j)
    {
      const __m512 b = _mm512_set1_ps(B[p * b_rs + j * b_cs]);
      _Pragma("GCC unroll 16") for (int v = 0; v < MV; ++v) acc[j][v]
          = _mm512_fmadd_ps(a[v], b, acc[j][v]);
    }
  }
  _Pragma("GCC unroll 16") for (int j = 0; j < NR; ++j)
      _Pragma("GCC unroll 16") for (int v = 0; v < MV; ++v)
  {
    float* c = C + j * ldc + 16 * v;
    if (v + 1 == MV)
      _mm512_mask_storeu_ps(c, last, acc[j][v]);
    else
      _mm512_storeu_ps(c, acc[j][v]);
  }
}

template <int MV>
__attribute__((target("avx512f"))) void
panelAvx512(int n,
            int k,
            const float* A,
            int lda,
            const float* B,
            int b_rs,
            int b_cs,
            const float* bias,
            float* C,
            int ldc,
            __mmask16 last)
{
  constexpr int NR = MV >= 3 ? 4 : 8;
  int j = 0;
  for (; j + NR <= n; j += NR)
    tileAvx512<MV, NR>(
        k, A, lda, B + j * b_cs, b_rs, b_cs, bias, C + j * ldc, ldc, last);
  for (; j < n; ++j)
    tileAvx512<MV, 1>(
        k, A, lda, B + j * b_cs, b_rs, b_cs, bias, C + j * ldc, ldc, last);
}

/** C (m x n) = A (m x k) * B' (k x n) (+ bias), B'(p, j) = B[p * b_rs + j * b_cs]. */
void
productAvx512(int m,
              int n,
              int k,
              const float* A,
              int lda,
              const float* B,
              int b_rs,
              int b_cs,
              const float* bias,
              float* C,
              int ldc)
{
  for (int i = 0; i < m; i += 64) {
    const int rows = std::min(64, m - i);
    const int mv = (rows + 15) / 16;
    const int tail = rows - 16 * (mv - 1);
    const __mmask16 last
        = static_cast<__mmask16>(tail == 16 ? 0xffff : (1u << tail) - 1u);
    const float* a = A + i;
    const float* bi = bias ? bias + i : nullptr;
    float* c = C + i;
    switch (mv) {
    case 1:
      panelAvx512<1>(n, k, a, lda, B, b_rs, b_cs, bi, c, ldc, last);
      break;
    case 2:
      panelAvx512<2>(n, k, a, lda, B, b_rs, b_cs, bi, c, ldc, last);
      break;
    case 3:
      panelAvx512<3>(n, k, a, lda, B, b_rs, b_cs, bi, c, ldc, last);
      break;
    default:
      panelAvx512<4>(n, k, a, lda, B, b_rs, b_cs, bi, c, ldc, last);
      break;
    }
  }
}
#endif

#ifdef PCL_WGICP_HAVE_AVX512_KERNEL
/** d[i] *= (a[i] > 0 ? 1 : slope) over one contiguous column of n values. */
__attribute__((target("avx512f"))) void
leakyBackwardAvx512(const float* a, float* d, int n, float slope)
{
  const __m512 s = _mm512_set1_ps(slope);
  const __m512 zero = _mm512_setzero_ps();
  for (int i = 0; i < n; i += 16) {
    const __mmask16 m
        = static_cast<__mmask16>(n - i >= 16 ? 0xffff : (1u << (n - i)) - 1u);
    const __m512 av = _mm512_maskz_loadu_ps(m, a + i);
    const __m512 dv = _mm512_maskz_loadu_ps(m, d + i);
    const __mmask16 negative = _mm512_mask_cmp_ps_mask(m, av, zero, _CMP_LE_OQ);
    _mm512_mask_storeu_ps(d + i, m, _mm512_mask_mul_ps(dv, negative, dv, s));
  }
}
#endif

/** dA <- dA * LReLU'(.) from the layer output A (nn::leakyReluBackward, vectorised). */
template <typename Scalar>
void
leakyBackward(const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& A,
              Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> dA,
              Scalar slope)
{
#ifdef PCL_WGICP_HAVE_AVX512_KERNEL
  if constexpr (std::is_same<Scalar, float>::value) {
    if (cpuHasAvx512()) {
      for (Eigen::Index j = 0; j < A.cols(); ++j)
        leakyBackwardAvx512(A.data() + j * A.outerStride(),
                            dA.data() + j * dA.outerStride(),
                            static_cast<int>(A.rows()),
                            slope);
      return;
    }
  }
#endif
  nn::leakyReluBackward<Scalar>(A, dA, slope);
}

/** C = A B + bias (transpose_b: C = A B^T + bias); bias may be null. */
template <typename Scalar>
void
product(const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& A,
        const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& B,
        bool transpose_b,
        const Scalar* bias,
        Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> C)
{
#ifdef PCL_WGICP_HAVE_AVX512_KERNEL
  if constexpr (std::is_same<Scalar, float>::value) {
    if (cpuHasAvx512()) {
      const int ldb = static_cast<int>(B.outerStride());
      productAvx512(static_cast<int>(C.rows()),
                    static_cast<int>(C.cols()),
                    static_cast<int>(A.cols()),
                    A.data(),
                    static_cast<int>(A.outerStride()),
                    B.data(),
                    transpose_b ? ldb : 1,
                    transpose_b ? 1 : ldb,
                    bias,
                    C.data(),
                    static_cast<int>(C.outerStride()));
      return;
    }
  }
#endif
  if (transpose_b)
    C.noalias() = A * B.transpose();
  else
    C.noalias() = A * B;
  if (bias)
    C.colwise() += Eigen::Map<const Eigen::Matrix<Scalar, -1, 1>>(bias, C.rows());
}
} // namespace

// ---------------------------------------------------------------- architecture

int
NetworkArchitecture::layerInputSize(int l) const
{
  const int p = numPointLayers();
  if (l == 0)
    return input_dim;
  if (l < p)
    return point_layers[l - 1];
  if (l == p)
    return 2 * globalFeatureSize();
  return head_layers[l - p - 1];
}

int
NetworkArchitecture::layerOutputSize(int l) const
{
  const int p = numPointLayers();
  return l < p ? point_layers[l] : head_layers[l - p];
}

Eigen::Index
NetworkArchitecture::weightOffset(int l) const
{
  Eigen::Index offset = 0;
  for (int k = 0; k < l; ++k)
    offset += static_cast<Eigen::Index>(layerOutputSize(k)) * (layerInputSize(k) + 1);
  return offset;
}

std::string
NetworkArchitecture::validationError() const
{
  std::ostringstream why;
  const auto bad_size = [](int s) { return s < 1 || s > kMaxLayerSize; };
  if (bad_size(input_dim))
    why << "input size " << input_dim << " is not in [1, " << kMaxLayerSize << "]";
  else if (point_layers.empty())
    why << "no point layers";
  else if (head_layers.empty())
    why << "no head layers";
  else if (std::any_of(point_layers.begin(), point_layers.end(), bad_size)
           || std::any_of(head_layers.begin(), head_layers.end(), bad_size))
    why << "a layer size is not in [1, " << kMaxLayerSize << "]";
  else if (head_layers.back() != 1)
    why << "the last head layer has " << head_layers.back()
        << " outputs (one weight per point needs 1)";
  else if (!(leaky_slope >= 0.0 && leaky_slope < 1.0))
    why << "LeakyReLU slope " << leaky_slope << " is not in [0, 1)";
  else if (numParameters() > kMaxParameters)
    why << numParameters() << " parameters exceed the limit of " << kMaxParameters;
  return why.str();
}

void
NetworkArchitecture::validate() const
{
  const std::string why = validationError();
  if (!why.empty())
    throw std::invalid_argument("pcl_wgicp::core::NetworkArchitecture: " + why);
}

// ---------------------------------------------------------------- network

template <typename Scalar>
WeightNetwork<Scalar>::WeightNetwork(const NetworkArchitecture& architecture)
    : architecture_(architecture)
{
  architecture_.validate();
  parameters_ = Vector::Zero(architecture_.numParameters());
  input_mean_ = Vector::Zero(architecture_.input_dim);
  input_std_ = Vector::Ones(architecture_.input_dim);
  input_inv_std_ = Vector::Ones(architecture_.input_dim);
  activations_.resize(architecture_.numLayers());
  deltas_.resize(architecture_.numLayers());
  transposed_weights_.resize(architecture_.numLayers());
}

template <typename Scalar>
void
WeightNetwork<Scalar>::initialize(std::uint32_t seed)
{
  PortableNormal normal(seed);
  const int last = architecture_.numLayers() - 1;
  const double slope = architecture_.leaky_slope;
  for (int l = 0; l <= last; ++l) {
    const double fan_in = architecture_.layerInputSize(l);
    const double fan_out = architecture_.layerOutputSize(l);
    // He for LeakyReLU layers; a tiny Xavier output layer so every w starts near 0.9.
    const double sigma = l < last ? std::sqrt(2.0 / ((1.0 + slope * slope) * fan_in))
                                  : 0.01 * std::sqrt(2.0 / (fan_in + fan_out));
    Scalar* w = parameters_.data() + architecture_.weightOffset(l);
    const Eigen::Index count = static_cast<Eigen::Index>(fan_in * fan_out);
    for (Eigen::Index i = 0; i < count; ++i)
      w[i] = static_cast<Scalar>(sigma * normal());
    Scalar* b = parameters_.data() + architecture_.biasOffset(l);
    std::fill(b, b + static_cast<Eigen::Index>(fan_out), Scalar(0));
  }
  parameters_(architecture_.biasOffset(last)) = static_cast<Scalar>(std::log(9.0));
  has_forward_ = false;
}

template <typename Scalar>
void
WeightNetwork<Scalar>::setParameters(const Vector& parameters)
{
  if (parameters.size() != architecture_.numParameters())
    throw std::invalid_argument("pcl_wgicp::core::WeightNetwork::setParameters: "
                                + std::to_string(parameters.size())
                                + " parameters given, the architecture has "
                                + std::to_string(architecture_.numParameters()));
  parameters_ = parameters;
  has_forward_ = false;
}

template <typename Scalar>
void
WeightNetwork<Scalar>::setInputStandardization(const Vector& mean, const Vector& std)
{
  const Eigen::Index d = architecture_.input_dim;
  if (mean.size() != d || std.size() != d)
    throw std::invalid_argument(
        "pcl_wgicp::core::WeightNetwork::setInputStandardization: expected "
        + std::to_string(d) + " means and standard deviations");
  if (!mean.allFinite() || !std.allFinite() || (std.array() <= Scalar(0)).any())
    throw std::invalid_argument(
        "pcl_wgicp::core::WeightNetwork::setInputStandardization: means must be finite "
        "and standard deviations finite and positive");
  input_mean_ = mean;
  input_std_ = std;
  input_inv_std_ = std.cwiseInverse();
  has_forward_ = false;
}

template <typename Scalar>
Eigen::Map<const typename WeightNetwork<Scalar>::Matrix>
WeightNetwork<Scalar>::localHeadWeights() const
{
  const int q = architecture_.numPointLayers();
  return Eigen::Map<const Matrix>(parameters_.data() + architecture_.weightOffset(q),
                                  architecture_.layerOutputSize(q),
                                  architecture_.globalFeatureSize());
}

template <typename Scalar>
Eigen::Map<const typename WeightNetwork<Scalar>::Matrix>
WeightNetwork<Scalar>::globalHeadWeights() const
{
  const int q = architecture_.numPointLayers();
  const Eigen::Index rows = architecture_.layerOutputSize(q);
  const Eigen::Index c = architecture_.globalFeatureSize();
  return Eigen::Map<const Matrix>(
      parameters_.data() + architecture_.weightOffset(q) + rows * c, rows, c);
}

template <typename Scalar>
int
WeightNetwork<Scalar>::resolvedThreads() const
{
  return threads_ > 0 ? threads_ : std::max(1, omp_get_max_threads());
}

template <typename Scalar>
void
WeightNetwork<Scalar>::reserve(Eigen::Index n)
{
  if (n <= capacity_)
    return;
  // Whole blocks, with some slack so that slowly growing clouds do not reallocate.
  const Eigen::Index blocks = (n + n / 4 + kBlockSize - 1) / kBlockSize;
  capacity_ = blocks * kBlockSize;
  const int layers = architecture_.numLayers();
  const Eigen::Index c = architecture_.globalFeatureSize();
  standardized_.resize(architecture_.input_dim, capacity_);
  for (int l = 0; l < layers; ++l)
    activations_[l].resize(architecture_.layerOutputSize(l), capacity_);
  block_max_.resize(c, blocks);
  global_.resize(c);
  argmax_.resize(c);
  head_bias_.resize(architecture_.layerOutputSize(architecture_.numPointLayers()));
  // Backward buffers are released here and sized on the first backward().
  for (auto& d : deltas_)
    d.resize(0, 0);
  local_grad_.resize(0, 0);
  block_gradients_.resize(0, 0);
  block_global_grad_.resize(0, 0);
}

template <typename Scalar>
void
WeightNetwork<Scalar>::forward(const Eigen::Ref<const Matrix>& inputs, Vector& weights)
{
  if (inputs.rows() != architecture_.input_dim)
    throw std::invalid_argument("pcl_wgicp::core::WeightNetwork::forward: inputs have "
                                + std::to_string(inputs.rows())
                                + " feature rows, the network expects "
                                + std::to_string(architecture_.input_dim));
  if (!inputs.allFinite())
    throw std::invalid_argument(
        "pcl_wgicp::core::WeightNetwork::forward: non-finite input feature");
  const Eigen::Index n = inputs.cols();
  weights.resize(n);
  n_ = n;
  has_forward_ = true;
  if (n == 0)
    return;
  reserve(n);

  const int p = architecture_.numPointLayers();
  const int layers = architecture_.numLayers();
  const Scalar slope = static_cast<Scalar>(architecture_.leaky_slope);
  const Eigen::Index blocks = (n + kBlockSize - 1) / kBlockSize;

#pragma omp parallel num_threads(resolvedThreads())
  {
    // Eigen would otherwise open a nested team inside a one-thread team.
    omp_set_num_threads(1);

    const auto point_mlp = [&](Eigen::Index b) {
      const BlockRange r = blockRange(b, kBlockSize, n);
      auto z = standardized_.middleCols(r.start, r.size);
      z = ((inputs.middleCols(r.start, r.size).colwise() - input_mean_)
               .array()
               .colwise()
           * input_inv_std_.array())
              .matrix();
      for (int l = 0; l < p; ++l) {
        auto out = activations_[l].middleCols(r.start, r.size);
        if (l == 0)
          product<Scalar>(layerWeights(l), z, false, layerBias(l).data(), out);
        else
          product<Scalar>(layerWeights(l),
                          activations_[l - 1].middleCols(r.start, r.size),
                          false,
                          layerBias(l).data(),
                          out);
        nn::leakyRelu<Scalar>(out, slope);
      }
      // Per-block max with vectorised column maxima; the argmax is found later,
      // only for the block that holds each channel's global max.
      const auto local = activations_[p - 1].middleCols(r.start, r.size);
      auto m = block_max_.col(b);
      m = local.col(0);
      for (Eigen::Index j = 1; j < r.size; ++j)
        m = m.cwiseMax(local.col(j));
    };

    const auto head = [&](Eigen::Index b) {
      const BlockRange r = blockRange(b, kBlockSize, n);
      for (int l = p; l < layers; ++l) {
        auto out = activations_[l].middleCols(r.start, r.size);
        if (l == p) {
          product<Scalar>(localHeadWeights(),
                          activations_[p - 1].middleCols(r.start, r.size),
                          false,
                          head_bias_.data(),
                          out);
        } else
          product<Scalar>(layerWeights(l),
                          activations_[l - 1].middleCols(r.start, r.size),
                          false,
                          layerBias(l).data(),
                          out);
        if (l + 1 < layers)
          nn::leakyRelu<Scalar>(out, slope);
        else
          nn::sigmoid<Scalar>(out);
      }
    };

#pragma omp for schedule(dynamic, 1)
    for (Eigen::Index b = 0; b < blocks; ++b)
      point_mlp(b);

#pragma omp single
    {
      // Max is order-independent; ties go to the lowest point index: the first
      // block reaching the max, and in it the first point.
      global_ = block_max_.col(0);
      for (Eigen::Index b = 1; b < blocks; ++b)
        global_ = global_.cwiseMax(block_max_.col(b));
      const auto& top = activations_[p - 1];
      for (Eigen::Index c = 0; c < global_.size(); ++c) {
        Eigen::Index b = 0;
        while (b + 1 < blocks && !(block_max_(c, b) == global_(c)))
          ++b;
        const BlockRange r = blockRange(b, kBlockSize, n);
        Eigen::Index j = r.start;
        while (j + 1 < r.start + r.size && !(top(c, j) == global_(c)))
          ++j;
        argmax_(c) = j;
      }
      // The global half of the head's first layer is the same for every point.
      head_bias_.noalias() = globalHeadWeights() * global_;
      head_bias_ += layerBias(p);
    }

#pragma omp for schedule(dynamic, 1)
    for (Eigen::Index b = 0; b < blocks; ++b)
      head(b);
  }
  weights = activations_[layers - 1].row(0).head(n).transpose();
}

template <typename Scalar>
void
WeightNetwork<Scalar>::backward(const Eigen::Ref<const Vector>& dL_dw,
                                Vector& dL_dparams,
                                Matrix* dL_dinputs)
{
  if (!has_forward_)
    throw std::logic_error(
        "pcl_wgicp::core::WeightNetwork::backward: call forward() first (the "
        "parameters or standardisation changed since, or it never ran)");
  if (dL_dw.size() != n_)
    throw std::invalid_argument("pcl_wgicp::core::WeightNetwork::backward: "
                                + std::to_string(dL_dw.size())
                                + " output gradients for the " + std::to_string(n_)
                                + " points of the last forward()");
  if (!dL_dw.allFinite())
    throw std::invalid_argument(
        "pcl_wgicp::core::WeightNetwork::backward: non-finite output gradient");
  const Eigen::Index n = n_;
  const Eigen::Index num_params = architecture_.numParameters();
  dL_dparams.resize(num_params);
  if (dL_dinputs)
    dL_dinputs->resize(architecture_.input_dim, n);
  if (n == 0) {
    dL_dparams.setZero();
    return;
  }

  const int p = architecture_.numPointLayers();
  const int layers = architecture_.numLayers();
  const Eigen::Index c = architecture_.globalFeatureSize();
  const Scalar slope = static_cast<Scalar>(architecture_.leaky_slope);
  const Eigen::Index blocks = (n + kBlockSize - 1) / kBlockSize;
  const Eigen::Index capacity_blocks = capacity_ / kBlockSize;
  if (block_gradients_.cols() != capacity_blocks) {
    for (int l = 0; l < layers; ++l)
      deltas_[l].resize(architecture_.layerOutputSize(l), capacity_);
    local_grad_.resize(c, capacity_);
    block_gradients_.resize(num_params, capacity_blocks);
    block_global_grad_.resize(c, capacity_blocks);
    global_grad_.resize(c);
  }

  // W^T of every layer, so that dX = W^T dY is a product with contiguous columns.
  for (int l = 0; l < layers; ++l)
    transposed_weights_[l] = layerWeights(l).transpose();

#pragma omp parallel num_threads(resolvedThreads())
  {
    omp_set_num_threads(1);

    const auto grad_w = [&](Eigen::Index b, int l) {
      return Eigen::Map<Matrix>(block_gradients_.col(b).data()
                                    + architecture_.weightOffset(l),
                                architecture_.layerOutputSize(l),
                                architecture_.layerInputSize(l));
    };
    const auto grad_b = [&](Eigen::Index b, int l) {
      return Eigen::Map<Vector>(block_gradients_.col(b).data()
                                    + architecture_.biasOffset(l),
                                architecture_.layerOutputSize(l));
    };

    // From dL/dw back to dL/dh_i (local) and this block's share of dL/dg.
    const auto head_backward = [&](Eigen::Index b) {
      const BlockRange r = blockRange(b, kBlockSize, n);
      auto d_out = deltas_[layers - 1].middleCols(r.start, r.size);
      d_out = dL_dw.segment(r.start, r.size).transpose();
      nn::sigmoidBackward<Scalar>(activations_[layers - 1].middleCols(r.start, r.size),
                                  d_out);
      for (int l = layers - 1; l > p; --l) {
        const auto in = activations_[l - 1].middleCols(r.start, r.size);
        const auto d = deltas_[l].middleCols(r.start, r.size);
        auto d_in = deltas_[l - 1].middleCols(r.start, r.size);
        product<Scalar>(d, in, true, nullptr, grad_w(b, l));
        grad_b(b, l).noalias() = d.rowwise().sum();
        product<Scalar>(transposed_weights_[l], d, false, nullptr, d_in);
        leakyBackward<Scalar>(in, d_in, slope);
      }
      const auto d = deltas_[p].middleCols(r.start, r.size);
      const auto local = activations_[p - 1].middleCols(r.start, r.size);
      auto gw = grad_w(b, p);
      auto gb = grad_b(b, p);
      gb.noalias() = d.rowwise().sum();
      product<Scalar>(d, local, true, nullptr, gw.leftCols(c));
      gw.rightCols(c).noalias() = gb * global_.transpose();
      product<Scalar>(transposed_weights_[p].topRows(c),
                      d,
                      false,
                      nullptr,
                      local_grad_.middleCols(r.start, r.size));
      block_global_grad_.col(b).noalias() = globalHeadWeights().transpose() * gb;
    };

    // From dL/dh_i (local + max-pool) back to the inputs.
    const auto point_backward = [&](Eigen::Index b) {
      const BlockRange r = blockRange(b, kBlockSize, n);
      auto d_top = deltas_[p - 1].middleCols(r.start, r.size);
      d_top = local_grad_.middleCols(r.start, r.size);
      leakyBackward<Scalar>(
          activations_[p - 1].middleCols(r.start, r.size), d_top, slope);
      for (int l = p - 1; l >= 0; --l) {
        const auto d = deltas_[l].middleCols(r.start, r.size);
        if (l == 0) {
          const auto z = standardized_.middleCols(r.start, r.size);
          product<Scalar>(d, z, true, nullptr, grad_w(b, 0));
          grad_b(b, 0).noalias() = d.rowwise().sum();
          if (dL_dinputs) {
            auto dx = dL_dinputs->middleCols(r.start, r.size);
            product<Scalar>(transposed_weights_[0], d, false, nullptr, dx);
            dx.array().colwise() *= input_inv_std_.array();
          }
        } else {
          const auto in = activations_[l - 1].middleCols(r.start, r.size);
          auto d_in = deltas_[l - 1].middleCols(r.start, r.size);
          product<Scalar>(d, in, true, nullptr, grad_w(b, l));
          grad_b(b, l).noalias() = d.rowwise().sum();
          product<Scalar>(transposed_weights_[l], d, false, nullptr, d_in);
          leakyBackward<Scalar>(in, d_in, slope);
        }
      }
    };

#pragma omp for schedule(dynamic, 1)
    for (Eigen::Index b = 0; b < blocks; ++b)
      head_backward(b);

#pragma omp single
    {
      global_grad_ = block_global_grad_.col(0);
      for (Eigen::Index b = 1; b < blocks; ++b)
        global_grad_ += block_global_grad_.col(b);
      nn::maxPoolBackward<Scalar>(argmax_, global_grad_, local_grad_.leftCols(n));
    }

#pragma omp for schedule(dynamic, 1)
    for (Eigen::Index b = 0; b < blocks; ++b)
      point_backward(b);

    // Sum the block slots in block order: the same sums for any thread count.
    constexpr Eigen::Index kRows = 512;
    const Eigen::Index chunks = (num_params + kRows - 1) / kRows;
#pragma omp for schedule(dynamic, 1)
    for (Eigen::Index k = 0; k < chunks; ++k) {
      const BlockRange r = blockRange(k, kRows, num_params);
      auto out = dL_dparams.segment(r.start, r.size);
      out = block_gradients_.col(0).segment(r.start, r.size);
      for (Eigen::Index b = 1; b < blocks; ++b)
        out += block_gradients_.col(b).segment(r.start, r.size);
    }
  }
}

// ---------------------------------------------------------------- Adam

template <typename Scalar>
void
AdamOptimizer<Scalar>::step(Eigen::Ref<Vector> parameters,
                            const Eigen::Ref<const Vector>& gradient)
{
  if (parameters.size() != m_.size() || gradient.size() != m_.size())
    throw std::invalid_argument(
        "pcl_wgicp::core::AdamOptimizer::step: expected " + std::to_string(m_.size())
        + " parameters and gradients, got " + std::to_string(parameters.size())
        + " and " + std::to_string(gradient.size()));
  if (!gradient.allFinite())
    throw std::invalid_argument(
        "pcl_wgicp::core::AdamOptimizer::step: non-finite gradient (state unchanged)");
  ++t_;
  const Scalar b1 = static_cast<Scalar>(options_.beta1);
  const Scalar b2 = static_cast<Scalar>(options_.beta2);
  m_ = b1 * m_ + (Scalar(1) - b1) * gradient;
  v_ = b2 * v_ + (Scalar(1) - b2) * gradient.cwiseAbs2();
  const double t = static_cast<double>(t_);
  const Scalar c1 = static_cast<Scalar>(1.0 - std::pow(options_.beta1, t));
  const Scalar c2 = static_cast<Scalar>(1.0 - std::pow(options_.beta2, t));
  const Scalar lr = static_cast<Scalar>(options_.learning_rate);
  const Scalar eps = static_cast<Scalar>(options_.epsilon);
  parameters.array() -= lr * (m_.array() / c1) / ((v_.array() / c2).sqrt() + eps);
}

template <typename Scalar>
void
AdamOptimizer<Scalar>::setState(const Vector& m, const Vector& v, std::int64_t t)
{
  if (m.size() != m_.size() || v.size() != v_.size() || t < 0)
    throw std::invalid_argument(
        "pcl_wgicp::core::AdamOptimizer::setState: moments of the wrong size or t < 0");
  m_ = m;
  v_ = v;
  t_ = t;
}

template class WeightNetwork<float>;
template class WeightNetwork<double>;
template class AdamOptimizer<float>;
template class AdamOptimizer<double>;

} // namespace core
} // namespace pcl_wgicp
