// Odometry's stages 1-3 of a frame (odometry/odometry.h): deskew, voxel downsampling,
// weights and covariances.
#include "frame_preparation.h"

#include <pcl_wgicp/common/stopwatch.h>
#include <pcl_wgicp/common/voxel_downsample.h>
#include <pcl_wgicp/core/deskew.h>

#include <memory>
#include <string>
#include <utility>

namespace pcl_wgicp
{
namespace odometry
{

template <typename PointT>
PreparedFrame<PointT>
prepareFrame(const FrameInput<PointT>& in,
             const OdometryOptions& options,
             StageTimes& ms)
{
  using Cloud = pcl::PointCloud<PointT>;
  using common::Clock;
  using common::msSince;
  const typename Cloud::ConstPtr& scan = in.scan;
  const std::vector<float>* times = in.times;
  PreparedFrame<PointT> frame;
  if (!scan)
    throw OdometryError("frame " + std::to_string(in.index) + ": no cloud");
  // Stage 1: deskew.
  auto t = Clock::now();
  typename Cloud::ConstPtr input = scan;
  if (in.motion_per_frame) {
    const core::SweepMotion motion(
        *in.motion_per_frame, options.frame_period, options.sweep);
    typename Cloud::Ptr deskewed(new Cloud(*scan));
    if (times)
      for (std::size_t i = 0; i < deskewed->size(); ++i) {
        auto& p = (*deskewed)[i];
        motion.applyAt((*times)[i], p.x, p.y, p.z);
      }
    else
      for (auto& p : *deskewed)
        motion.apply(p.x, p.y, p.z);
    input = deskewed;
    ms.deskew = msSince(t);
  }
  // Stage 2: downsample.
  t = Clock::now();
  if (options.voxel_size > 0.0) {
    frame.cloud = common::voxelDownsample<PointT>(input, options.voxel_size);
  } else
    frame.cloud = input;
  ms.downsample = msSince(t);
  if (frame.cloud->size() < options.min_points)
    throw OdometryError("only " + std::to_string(frame.cloud->size())
                        + " points after voxel downsampling");
  // Stage 3: covariances and weights.
  if (PointWeightEstimation<PointT>* estimator = in.estimator) {
    t = Clock::now();
    pcl::PointCloud<PointWeight> weights;
    estimator->setInputCloud(frame.cloud);
    estimator->compute(weights);
    if (weights.size() != frame.cloud->size())
      throw OdometryError("frame " + std::to_string(in.index)
                          + ": the weight estimation failed");
    auto values = std::make_shared<std::vector<float>>(weights.size());
    for (std::size_t i = 0; i < weights.size(); ++i)
      (*values)[i] = weights[i].weight;
    frame.weights = std::move(values);
    frame.covariances = estimator->getCovariances(); // null for a cell model
    frame.tree = estimator->getSearchTree();
    ms.network = msSince(t);
  }
  return frame;
}

// The point types of Odometry's instantiations (odometry.cpp).
#define PCL_WGICP_INSTANTIATE_PREPARE_FRAME(PointT)                                    \
  template PreparedFrame<PointT> prepareFrame<PointT>(                                 \
      const FrameInput<PointT>&, const OdometryOptions&, StageTimes&);
PCL_WGICP_INSTANTIATE_PREPARE_FRAME(pcl::PointXYZ)
PCL_WGICP_INSTANTIATE_PREPARE_FRAME(pcl::PointXYZI)
#undef PCL_WGICP_INSTANTIATE_PREPARE_FRAME

} // namespace odometry
} // namespace pcl_wgicp
