#include <pcl_wgicp/core/weight_network.h>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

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
  block_argmax_.resize(c, blocks);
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
          nn::linearForward<Scalar>(layerWeights(l), layerBias(l), z, out);
        else
          nn::linearForward<Scalar>(layerWeights(l),
                                    layerBias(l),
                                    activations_[l - 1].middleCols(r.start, r.size),
                                    out);
        nn::leakyRelu<Scalar>(out, slope);
      }
      nn::maxPool<Scalar>(activations_[p - 1].middleCols(r.start, r.size),
                          block_max_.col(b),
                          block_argmax_.col(b));
    };

    const auto head = [&](Eigen::Index b) {
      const BlockRange r = blockRange(b, kBlockSize, n);
      for (int l = p; l < layers; ++l) {
        auto out = activations_[l].middleCols(r.start, r.size);
        if (l == p) {
          out.noalias()
              = localHeadWeights() * activations_[p - 1].middleCols(r.start, r.size);
          out.colwise() += head_bias_;
        } else
          nn::linearForward<Scalar>(layerWeights(l),
                                    layerBias(l),
                                    activations_[l - 1].middleCols(r.start, r.size),
                                    out);
        if (l + 1 < layers)
          nn::leakyRelu<Scalar>(out, slope);
        else
          nn::sigmoid<Scalar>(out);
      }
    };

#pragma omp for schedule(static)
    for (Eigen::Index b = 0; b < blocks; ++b)
      point_mlp(b);

#pragma omp single
    {
      // Max is order-independent; ties go to the lowest point index.
      global_ = block_max_.col(0);
      argmax_ = block_argmax_.col(0);
      for (Eigen::Index b = 1; b < blocks; ++b)
        for (Eigen::Index c = 0; c < global_.size(); ++c)
          if (block_max_(c, b) > global_(c)) {
            global_(c) = block_max_(c, b);
            argmax_(c) = block_argmax_(c, b) + b * kBlockSize;
          }
      // The global half of the head's first layer is the same for every point.
      head_bias_.noalias() = globalHeadWeights() * global_;
      head_bias_ += layerBias(p);
    }

#pragma omp for schedule(static)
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
        nn::linearBackwardParameters<Scalar>(in, d, grad_w(b, l), grad_b(b, l));
        nn::linearBackwardInput<Scalar>(layerWeights(l), d, d_in);
        nn::leakyReluBackward<Scalar>(in, d_in, slope);
      }
      const auto d = deltas_[p].middleCols(r.start, r.size);
      const auto local = activations_[p - 1].middleCols(r.start, r.size);
      auto gw = grad_w(b, p);
      auto gb = grad_b(b, p);
      gb.noalias() = d.rowwise().sum();
      gw.leftCols(c).noalias() = d * local.transpose();
      gw.rightCols(c).noalias() = gb * global_.transpose();
      local_grad_.middleCols(r.start, r.size).noalias()
          = localHeadWeights().transpose() * d;
      block_global_grad_.col(b).noalias() = globalHeadWeights().transpose() * gb;
    };

    // From dL/dh_i (local + max-pool) back to the inputs.
    const auto point_backward = [&](Eigen::Index b) {
      const BlockRange r = blockRange(b, kBlockSize, n);
      auto d_top = deltas_[p - 1].middleCols(r.start, r.size);
      d_top = local_grad_.middleCols(r.start, r.size);
      nn::leakyReluBackward<Scalar>(
          activations_[p - 1].middleCols(r.start, r.size), d_top, slope);
      for (int l = p - 1; l >= 0; --l) {
        const auto d = deltas_[l].middleCols(r.start, r.size);
        if (l == 0) {
          const auto z = standardized_.middleCols(r.start, r.size);
          nn::linearBackwardParameters<Scalar>(z, d, grad_w(b, 0), grad_b(b, 0));
          if (dL_dinputs) {
            auto dx = dL_dinputs->middleCols(r.start, r.size);
            nn::linearBackwardInput<Scalar>(layerWeights(0), d, dx);
            dx.array().colwise() *= input_inv_std_.array();
          }
        } else {
          const auto in = activations_[l - 1].middleCols(r.start, r.size);
          auto d_in = deltas_[l - 1].middleCols(r.start, r.size);
          nn::linearBackwardParameters<Scalar>(in, d, grad_w(b, l), grad_b(b, l));
          nn::linearBackwardInput<Scalar>(layerWeights(l), d, d_in);
          nn::leakyReluBackward<Scalar>(in, d_in, slope);
        }
      }
    };

#pragma omp for schedule(static)
    for (Eigen::Index b = 0; b < blocks; ++b)
      head_backward(b);

#pragma omp single
    {
      global_grad_ = block_global_grad_.col(0);
      for (Eigen::Index b = 1; b < blocks; ++b)
        global_grad_ += block_global_grad_.col(b);
      nn::maxPoolBackward<Scalar>(argmax_, global_grad_, local_grad_.leftCols(n));
    }

#pragma omp for schedule(static)
    for (Eigen::Index b = 0; b < blocks; ++b)
      point_backward(b);

    // Sum the block slots in block order: the same sums for any thread count.
    constexpr Eigen::Index kRows = 512;
    const Eigen::Index chunks = (num_params + kRows - 1) / kRows;
#pragma omp for schedule(static)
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
