#include <pcl_wgicp/common/parallel.h>
#include <pcl_wgicp/common/threads.h>
#include <pcl_wgicp/core/weight_network.h>

#include "network_kernels.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

namespace pcl_wgicp
{
namespace core
{

namespace
{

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

} // namespace

using kernels::blockRange;
using kernels::BlockRange;
using kernels::product;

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
  return common::resolveThreadCount(threads_);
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
WeightNetwork<Scalar>::adoptBuffers(WeightNetwork& other)
{
  if (&other == this || !(other.architecture_ == architecture_)
      || other.capacity_ <= capacity_)
    return;
  std::swap(capacity_, other.capacity_);
  standardized_.swap(other.standardized_);
  activations_.swap(other.activations_);
  block_max_.swap(other.block_max_);
  global_.swap(other.global_);
  argmax_.swap(other.argmax_);
  head_bias_.swap(other.head_bias_);
  deltas_.swap(other.deltas_);
  local_grad_.swap(other.local_grad_);
  block_gradients_.swap(other.block_gradients_);
  block_global_grad_.swap(other.block_global_grad_);
  has_forward_ = other.has_forward_ = false;
  n_ = other.n_ = 0;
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

  // Eigen's own OpenMP products are off in the library (EIGEN_DONT_PARALLELIZE): the
  // blocks are the parallel unit.
  const int threads = resolvedThreads();
  const auto point_mlp = [&](Eigen::Index b) {
    const BlockRange r = blockRange(b, kBlockSize, n);
    auto z = standardized_.middleCols(r.start, r.size);
    z = ((inputs.middleCols(r.start, r.size).colwise() - input_mean_).array().colwise()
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

  common::parallelFor(static_cast<int>(blocks), threads, [&](int b) { point_mlp(b); });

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

  common::parallelFor(static_cast<int>(blocks), threads, [&](int b) { head(b); });
  weights = activations_[layers - 1].row(0).head(n).transpose();
}

template class WeightNetwork<float>;
template class WeightNetwork<double>;

} // namespace core
} // namespace pcl_wgicp
