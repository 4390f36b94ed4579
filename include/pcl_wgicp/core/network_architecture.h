/**
 * Layer sizes of the per-point weight network (weight_network.h).
 */
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

/** \brief Layer sizes of the weight network; the default of docs/ARCHITECTURE.md §4 is
 * 10 -> 32 -> 64 (point MLP), max-pool, [64 | 64] -> 64 -> 32 -> 1 (head).
 *
 * Layers are numbered 0 .. numLayers()-1: the point layers first, then the head.
 * Layer l has a weight matrix of layerOutputSize(l) x layerInputSize(l) and a bias.
 */
struct NetworkArchitecture {
  /** \brief Number of input features per point (default 10). */
  int input_dim = 10;
  /** \brief Output sizes of the shared point layers (default {32, 64}). */
  std::vector<int> point_layers{ 32, 64 };
  /** \brief Output sizes of the head layers; the last must be 1 (default {64, 32, 1}).
   */
  std::vector<int> head_layers{ 64, 32, 1 };
  /** \brief Negative-side slope of every hidden LeakyReLU, in [0, 1) (default 0.01). */
  double leaky_slope = 0.01;

  /** \brief Total number of layers (point layers + head layers). */
  int numLayers() const
  {
    return static_cast<int>(point_layers.size() + head_layers.size());
  }

  /** \brief Number of point layers. */
  int numPointLayers() const
  {
    return static_cast<int>(point_layers.size());
  }

  /** \brief Size of the per-point (and of the global) feature that is max-pooled. */
  int globalFeatureSize() const
  {
    return point_layers.empty() ? 0 : point_layers.back();
  }

  /** \brief Input size of layer l (the head's first layer sees [local | global]). */
  int layerInputSize(int l) const;

  /** \brief Output size of layer l. */
  int layerOutputSize(int l) const;

  /** \brief Offset of layer l's weight matrix (column-major) in the flat parameters. */
  Eigen::Index weightOffset(int l) const;

  /** \brief Offset of layer l's bias in the flat parameters (right after its weights).
   */
  Eigen::Index biasOffset(int l) const
  {
    return weightOffset(l)
           + static_cast<Eigen::Index>(layerOutputSize(l)) * layerInputSize(l);
  }

  /** \brief Length of the flat parameter vector. */
  Eigen::Index numParameters() const
  {
    return weightOffset(numLayers());
  }

  /** \brief Empty if the architecture is usable, else what is wrong with it. */
  std::string validationError() const;

  /** \brief Throw std::invalid_argument with validationError() unless it is empty. */
  void validate() const;

  /** \brief Equal layer sizes and slope. */
  bool operator==(const NetworkArchitecture& other) const
  {
    return input_dim == other.input_dim && point_layers == other.point_layers
           && head_layers == other.head_layers && leaky_slope == other.leaky_slope;
  }

  /** \brief Not operator==. */
  bool operator!=(const NetworkArchitecture& other) const
  {
    return !(*this == other);
  }
};

} // namespace core
} // namespace pcl_wgicp
