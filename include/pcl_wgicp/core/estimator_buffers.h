/**
 * The large working buffers of a PointWeightEstimation, kept for the next estimator
 * created on the same thread.
 *
 * PCL users construct feature estimators inside their loops. Every fresh estimator
 * would otherwise allocate megabytes (the network's activations, the neighbourhood
 * decompositions) and the allocator, seeing them all freed again, returns them to the
 * operating system: each new estimator then pays a page fault per 4 KiB page, which on
 * a virtual machine costs more than the computation (docs/BENCHMARKS.md, "Fresh
 * objects and memory reuse"). A destroyed estimator leaves its buffers in a one-slot,
 * per-thread store (common::SpareBuffers); the next one takes them.
 */
#pragma once

#include <pcl_wgicp/common/spare_buffers.h>
#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/core/kdtree.h>
#include <pcl_wgicp/core/weight_network.h>

#include <cstddef>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

/** \brief Buffers that keep their capacity from one cloud to the next. */
struct EstimatorBuffers {
  KdTree::Points points;                 ///< the cloud as float points
  std::vector<NeighbourhoodEigen> eigen; ///< per-point neighbourhood decompositions
  WeightNetwork<float> network; ///< its forward-pass buffers (see adoptBuffers)

  /** \brief For the store: the point capacity (0: nothing worth keeping). */
  std::size_t capacity() const
  {
    return points.capacity();
  }

  /** \brief For the store: empty the arrays, keeping their storage. */
  void clear()
  {
    points.clear();
    eigen.clear();
  }
};

/** \brief The per-thread store of one estimator's buffers: keep() when an estimator is
 * destroyed, take(0) when a new one first computes. */
using SpareEstimatorBuffers = common::SpareBuffers<EstimatorBuffers, 1>;

} // namespace core
} // namespace pcl_wgicp
