#include <pcl_wgicp/core/network_architecture.h>

#include <sstream>

namespace pcl_wgicp
{
namespace core
{

namespace
{

constexpr int kMaxLayerSize = 1 << 16;
constexpr Eigen::Index kMaxParameters = Eigen::Index(1) << 28;

} // namespace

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

} // namespace core
} // namespace pcl_wgicp
