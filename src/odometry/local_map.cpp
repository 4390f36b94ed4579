// The local map of scan-to-map odometry (local_map.h).
#include "local_map.h"

#include <pcl_wgicp/common/voxel_centroids.h>

#include <pcl/point_types.h>

#include <type_traits>
#include <utility>

namespace pcl_wgicp
{
namespace odometry
{

namespace
{

/** Whether a point type has an intensity field. */
template <typename P, typename = void> struct HasIntensity : std::false_type {
};
template <typename P>
struct HasIntensity<P, std::void_t<decltype(std::declval<P&>().intensity)>>
    : std::true_type {
};

} // namespace

template <typename PointT>
void
LocalMap<PointT>::add(typename Cloud::ConstPtr cloud,
                      std::shared_ptr<const std::vector<float>> weights,
                      const Eigen::Matrix4d& pose)
{
  const bool weighted = weights != nullptr;
  keyframes_.push_back({ std::move(cloud), std::move(weights), pose });
  while (keyframes_.size() > static_cast<std::size_t>(max_keyframes_))
    keyframes_.pop_front();
  typename Cloud::Ptr map(new Cloud);
  weights_.clear();
  auto append = [&](const Eigen::Vector3d& q, float intensity, float weight) {
    PointT p;
    p.x = static_cast<float>(q.x());
    p.y = static_cast<float>(q.y());
    p.z = static_cast<float>(q.z());
    if constexpr (HasIntensity<PointT>::value)
      p.intensity = intensity;
    map->push_back(p);
    if (weighted)
      weights_.push_back(weight);
  };
  common::VoxelCentroids voxels(voxel_size_ > 0.0 ? voxel_size_ : 1.0);
  if (voxel_size_ <= 0.0) { // every point of every keyframe goes into the map
    std::size_t total = 0;
    for (const auto& k : keyframes_)
      total += k.cloud->size();
    map->reserve(total);
    if (weighted)
      weights_.reserve(total);
  }
  for (const auto& k : keyframes_) {
    const Eigen::Matrix3d R = k.pose.template topLeftCorner<3, 3>();
    const Eigen::Vector3d tr = k.pose.template topRightCorner<3, 1>();
    for (std::size_t i = 0; i < k.cloud->size(); ++i) {
      const PointT& p = (*k.cloud)[i];
      float intensity = 0.0f;
      if constexpr (HasIntensity<PointT>::value)
        intensity = p.intensity;
      const float weight = k.weights ? (*k.weights)[i] : 1.0f;
      const Eigen::Vector3d q = R * p.getVector3fMap().template cast<double>() + tr;
      if (voxel_size_ > 0.0)
        voxels.add(q, intensity, weight);
      else if (q.allFinite())
        append(q, intensity, weight);
    }
  }
  // Sized once: growing a map of ~10^5 points by doubling left a transient of twice its
  // size at every keyframe (docs/RELIABILITY.md §7).
  const std::vector<common::VoxelCentroids::Centroid> centroids = voxels.centroids();
  map->reserve(map->size() + centroids.size());
  if (weighted)
    weights_.reserve(weights_.size() + centroids.size());
  for (const auto& c : centroids)
    append(c.position, c.intensity, c.weight);
  map_ = map;
}

template class LocalMap<pcl::PointXYZ>;
template class LocalMap<pcl::PointXYZI>;

} // namespace odometry
} // namespace pcl_wgicp
