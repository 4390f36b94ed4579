/**
 * PCL <-> registration core for WeightedGeneralizedIterativeClosestPoint: clouds
 * to the core's float arrays (with the `weight` field), and the user's
 * pcl::search trees (setSearchMethodTarget / setSearchMethodSource) as the
 * core's covariance and correspondence searches. Pulls in PCL's search and
 * FLANN template bodies, which a point type PCL does not pre-compile needs;
 * included only through impl/wgicp.hpp.
 */
#pragma once

#include <pcl_wgicp/core/cloud_state.h>
#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/core/wgicp_factor.h>
#include <pcl_wgicp/point_types.h>

#include <pcl/point_cloud.h>
#include <pcl/type_traits.h>

#ifndef PCL_WGICP_PCL_PRECOMPILED_TYPE
#include <pcl/impl/pcl_base.hpp>
#include <pcl/kdtree/impl/kdtree_flann.hpp>
#include <pcl/search/impl/kdtree.hpp>
#include <pcl/search/impl/search.hpp>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <utility>
#include <vector>

namespace pcl_wgicp
{
namespace detail
{

/** The weights of a PointWeight cloud as a shared vector (null for a null cloud). */
inline std::shared_ptr<const std::vector<float>>
weightValues(const pcl::PointCloud<PointWeight>::ConstPtr& cloud)
{
  if (!cloud)
    return nullptr;
  auto values = std::make_shared<std::vector<float>>(cloud->size());
  for (std::size_t i = 0; i < cloud->size(); ++i)
    (*values)[i] = (*cloud)[i].weight;
  return values;
}

/** Cloud -> float xyz array (NaN for non-finite points) and, when the point
 * type has a `weight` field, its values. */
template <typename PointT>
void
toPoints(const pcl::PointCloud<PointT>& cloud,
         core::KdTree::Points& points,
         std::vector<double>* field_weights = nullptr)
{
  points.resize(cloud.size());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const PointT& p = cloud[i];
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
      points[i] = Eigen::Vector3f(p.x, p.y, p.z);
    else
      points[i] = Eigen::Vector3f(nan, nan, nan);
  }
  if constexpr (pcl::traits::has_field<PointT, pcl::fields::weight>::value) {
    using FieldT = typename pcl::traits::datatype<PointT, pcl::fields::weight>::type;
    if (!field_weights)
      return;
    field_weights->resize(cloud.size());
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      FieldT value;
      std::memcpy(&value,
                  reinterpret_cast<const std::uint8_t*>(&cloud[i])
                      + pcl::traits::offset<PointT, pcl::fields::weight>::value,
                  sizeof(FieldT));
      (*field_weights)[i] = static_cast<double>(value);
    }
  }
}

/** A cloud state that is out of date (a new cloud was set) takes the cloud's points and
 * `weight` field values; a null cloud leaves it as it is. */
template <typename PointT>
void
syncState(core::CloudState& state, const pcl::PointCloud<PointT>* cloud)
{
  if (!state.dirty || !cloud)
    return;
  core::KdTree::Points points;
  std::vector<double> field;
  toPoints(*cloud, points, &field);
  state.assign(std::move(points), std::move(field));
}

/** Covariances through a pcl::search tree (the user's search method). */
template <typename PointT>
bool
covariancesWithPclTree(const pcl::PointCloud<PointT>& cloud,
                       const core::KdTree::Points& points,
                       pcl::search::KdTree<PointT>& tree,
                       int k,
                       double epsilon,
                       core::Matrix3dVector& covariances)
{
  covariances.assign(cloud.size(), Eigen::Matrix3d::Identity());
  pcl::Indices idx;
  std::vector<float> sq;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!points[i].allFinite())
      continue;
    if (tree.nearestKSearch(cloud[i], k, idx, sq) < k)
      return false;
    const core::NeighbourhoodEigen e
        = core::decomposeCovariance(core::sampleCovariance(points, idx.data(), k));
    covariances[i] = core::regularizedCovariance(e.normal, epsilon);
  }
  return true;
}

/** Correspondences through a pcl::search tree, skipping rejected targets
 * (queries more neighbours when some have to be skipped). */
template <typename PointT, typename Tree>
core::NeighbourSearch
pclTreeSearch(const Tree* tree,
              const std::vector<char>* active,
              std::size_t target_size)
{
  return [tree, active, target_size](
             int, const Eigen::Vector3f& q, int k, float max_sq, int* idx, float* sq)
             -> int {
    PointT query;
    query.x = q.x();
    query.y = q.y();
    query.z = q.z();
    pcl::Indices found_idx;
    std::vector<float> found_sq;
    int want = k;
    while (true) {
      const int found = tree->nearestKSearch(query, want, found_idx, found_sq);
      int count = 0;
      for (int m = 0; m < found && count < k; ++m) {
        if (!(found_sq[m] < max_sq))
          break;
        if (!(*active)[found_idx[m]])
          continue;
        idx[count] = found_idx[m];
        sq[count] = found_sq[m];
        ++count;
      }
      const bool exhausted = found < want
                             || static_cast<std::size_t>(want) >= target_size
                             || (found > 0 && !(found_sq[found - 1] < max_sq));
      if (count == k || exhausted)
        return count;
      want = static_cast<int>(
          std::min<std::size_t>(target_size, 2 * static_cast<std::size_t>(want)));
    }
  };
}

} // namespace detail
} // namespace pcl_wgicp
