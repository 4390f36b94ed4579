/**
 * The cheap first-stage neighbourhood of the weight network (docs/ARCHITECTURE.md §4,
 * "Two stages"): instead of each point's k nearest neighbours, the points of the
 * 3 x 3 x 3 block of grid cells around the point's cell. One sort of the points by cell
 * and nine range look-ups per occupied cell replace a k-NN query per point, so the
 * network's inputs cost a small fraction of the k = 20 covariances, which the
 * registration then computes only for the points the weights keep.
 *
 * Every point of a cell gets the eigen-decomposition of the same block's sample
 * covariance (divided by the count); a block with one point is degenerate (zero
 * eigenvalues, normal z), as core::decomposeCovariance gives it. Each point's own
 * distance from the block's plane tells the points of a cell apart. The result does not
 * depend on the thread count or on the order of the points.
 */
#pragma once

#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/core/kdtree.h>

#include <vector>

namespace pcl_wgicp
{
namespace core
{

/** \brief Side of the cells of the first-stage neighbourhood in metres: the block of
 * 3 x 3 x 3 cells spans 3 m, about the extent of 20 neighbours at a 0.5 m voxel. Part
 * of the definition of the cell_* features (docs/MODEL_FORMAT.md). */
constexpr double kFeatureCellSize = 1.0;

/** \brief The eigen-decomposition of each point's cell-block covariance.
 * \param[in] points the cloud; non-finite points get the default (degenerate) entry
 *            and are not counted in any block
 * \param[in] cell the cell side in metres (> 0)
 * \param[in] threads worker threads (0: all)
 * \param[out] eigen one entry per point
 * \param[out] plane_offsets when given, one per point: |n . (p - mean)|, the point's
 *            distance in metres from its block's best-fitting plane (n the block's
 *            normal, mean its centroid); 0 for non-finite points. What tells apart the
 *            points of one block (a car's points from the road's under it).
 */
void computeCellNeighbourhoods(const KdTree::Points& points,
                               double cell,
                               int threads,
                               std::vector<NeighbourhoodEigen>& eigen,
                               std::vector<double>* plane_offsets = nullptr);

} // namespace core
} // namespace pcl_wgicp
