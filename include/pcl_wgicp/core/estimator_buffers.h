/**
 * The large working buffers of a PointWeightEstimation, kept for the next estimator
 * created on the same thread.
 *
 * PCL users construct feature estimators inside their loops. Every fresh estimator
 * would otherwise allocate megabytes (the network's activations, the neighbourhood
 * decompositions) and the allocator, seeing them all freed again, returns them to the
 * operating system: each new estimator then pays a page fault per 4 KiB page, which on
 * a virtual machine costs more than the computation (docs/BENCHMARKS.md, "Fresh
 * estimators"). A destroyed estimator leaves its buffers in a one-slot, per-thread
 * spare; the next one takes them.
 */
#pragma once

#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/core/kdtree.h>
#include <pcl_wgicp/core/weight_network.h>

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
};

/** \brief Leave buffers in this thread's spare slot (replacing what was there). */
void keepSpareEstimatorBuffers(EstimatorBuffers&& buffers);

/** \brief Take the buffers from this thread's spare slot (empty ones when there are
 * none); the slot is left empty. */
EstimatorBuffers takeSpareEstimatorBuffers();

} // namespace core
} // namespace pcl_wgicp
