// Private to the odometry's sources: the local map of scan-to-map odometry.
#pragma once

#include <pcl/point_cloud.h>

#include <Eigen/Core>

#include <deque>
#include <memory>
#include <vector>

namespace pcl_wgicp
{
namespace odometry
{

/** The last few keyframes and the map built from them, in frame 0's coordinates: one
 * centroid per voxel with the mean weight (rejection then drops the map's
 * lowest-weighted points, as it drops the previous frame's frame-to-frame), or, without
 * downsampling, all their points. Instantiated for pcl::PointXYZ and pcl::PointXYZI. */
template <typename PointT> class LocalMap
{
public:
  using Cloud = pcl::PointCloud<PointT>;

  /** \param max_keyframes how many keyframes the map holds
   * \param voxel_size the map's voxel size; <= 0 keeps every point */
  LocalMap(int max_keyframes = 0, double voxel_size = 0.0)
      : max_keyframes_(max_keyframes), voxel_size_(voxel_size)
  {
  }

  /** The keyframe (its cloud in its own coordinates, its weights or null, its pose
   * T_0_k) joins, the oldest beyond max_keyframes leaves, and the map is rebuilt. */
  void add(typename Cloud::ConstPtr cloud,
           std::shared_ptr<const std::vector<float>> weights,
           const Eigen::Matrix4d& pose);

  /** No keyframe, no map. */
  void clear()
  {
    keyframes_.clear();
    map_.reset();
    weights_.clear();
  }

  /** The map (null before the first keyframe). */
  const typename Cloud::Ptr& cloud() const
  {
    return map_;
  }

  /** Whether the keyframes have weights. */
  bool weighted() const
  {
    return !keyframes_.empty() && keyframes_.back().weights != nullptr;
  }

  /** The map's weights, indexed like cloud() (empty when unweighted); the caller may
   * move them out. */
  std::vector<float>& weights()
  {
    return weights_;
  }

private:
  struct Keyframe {
    typename Cloud::ConstPtr cloud;
    std::shared_ptr<const std::vector<float>> weights; ///< null: unweighted
    Eigen::Matrix4d pose;
  };

  int max_keyframes_;
  double voxel_size_;
  std::deque<Keyframe> keyframes_;
  typename Cloud::Ptr map_;
  std::vector<float> weights_;
};

} // namespace odometry
} // namespace pcl_wgicp
