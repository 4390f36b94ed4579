// What the mapper gives back (mapping/mapper.h): poses, keyframes, loops, graph
// residuals, times and the map.
#include <pcl_wgicp/mapping/mapper.h>

#include <pcl_wgicp/common/voxel_centroids.h>

#include "mapper_impl.h"

#include <algorithm>
#include <cstdint>
#include <stdexcept>

namespace pcl_wgicp
{
namespace mapping
{

std::size_t
Mapper::size() const
{
  return impl_->odometry.getRecords().size();
}

std::size_t
Mapper::numKeyframes() const
{
  return impl_->keyframes.size();
}

PoseVector
Mapper::getOdometryPoses() const
{
  return impl_->odometry.getPoses();
}

PoseVector
Mapper::getPoses() const
{
  if (impl_->accepted == 0) // no loop: the odometry as it is (no rounding of the chain)
    return getOdometryPoses();
  const auto& records = impl_->odometry.getRecords();
  const auto& keyframes = impl_->keyframes;
  PoseVector poses;
  poses.reserve(records.size());
  std::size_t k = 0;
  for (const auto& r : records) {
    while (k + 1 < keyframes.size() && keyframes[k + 1].frame <= r.index)
      ++k;
    if (keyframes.empty()) {
      poses.push_back(r.pose);
      continue;
    }
    poses.push_back(impl_->graph.getPose(k) * keyframes[k].odometry_pose.inverse()
                    * r.pose);
  }
  return poses;
}

std::vector<std::size_t>
Mapper::getKeyframeFrames() const
{
  std::vector<std::size_t> frames;
  for (const auto& k : impl_->keyframes)
    frames.push_back(k.frame);
  return frames;
}

const std::vector<LoopRecord>&
Mapper::getLoops() const
{
  return impl_->loops;
}

std::size_t
Mapper::numAcceptedLoops() const
{
  return impl_->accepted;
}

std::size_t
Mapper::numCandidatesOutsideSearchRadius() const
{
  return impl_->outside_search_radius;
}

GraphResiduals
Mapper::getGraphResiduals() const
{
  std::vector<double> odometry, loops;
  const PoseGraph& graph = impl_->graph;
  for (std::size_t e = 0; e < graph.numEdges(); ++e)
    (graph.getEdges()[e].robust ? loops : odometry)
        .push_back(graph.whitenedResidualNorm(e));
  auto median = [](std::vector<double>& v) {
    if (v.empty())
      return 0.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  return { median(odometry), median(loops) };
}

const MappingTimes&
Mapper::getTimes() const
{
  return impl_->times;
}

const std::vector<odometry::FrameRecord>&
Mapper::getRecords() const
{
  return impl_->odometry.getRecords();
}

bool
Mapper::hasWeights() const
{
  return !impl_->keyframes.empty() && impl_->keyframes.front().weights != nullptr;
}

const MappingOptions&
Mapper::getOptions() const
{
  return impl_->options;
}

Mapper::MapCloud::Ptr
Mapper::buildMap(double voxel) const
{
  if (!(voxel > 0.0))
    throw std::invalid_argument("Mapper::buildMap: the voxel size must be > 0");
  common::VoxelCentroids voxels(voxel);
  for (std::size_t k = 0; k < impl_->keyframes.size(); ++k) {
    const auto& kf = impl_->keyframes[k];
    const Eigen::Matrix4d& T = impl_->graph.getPose(k);
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = T.topRightCorner<3, 1>();
    for (std::size_t i = 0; i < kf.cloud->size(); ++i) {
      const auto& p = (*kf.cloud)[i];
      voxels.add(R * p.getVector3fMap().cast<double>() + t,
                 p.intensity,
                 kf.weights ? (*kf.weights)[i] : 1.0f);
    }
  }
  MapCloud::Ptr map(new MapCloud);
  map->reserve(voxels.size());
  for (const auto& c : voxels.centroids()) {
    PointXYZIW p;
    p.x = static_cast<float>(c.position.x());
    p.y = static_cast<float>(c.position.y());
    p.z = static_cast<float>(c.position.z());
    p.intensity = c.intensity;
    p.weight = c.weight;
    map->push_back(p);
  }
  map->width = static_cast<std::uint32_t>(map->size());
  map->height = 1;
  map->is_dense = true;
  return map;
}

} // namespace mapping
} // namespace pcl_wgicp
