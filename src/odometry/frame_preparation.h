// Private to the odometry's sources: a frame's stages 1-3 (frame_preparation.cpp).
#pragma once

#include <pcl_wgicp/odometry/odometry.h>
#include <pcl_wgicp/point_weight_estimation.h>

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace pcl_wgicp
{
namespace odometry
{

/** What stages 1-3 of a frame take besides the options. */
template <typename PointT> struct FrameInput {
  typename pcl::PointCloud<PointT>::ConstPtr scan;
  /** Per-point times (OdometryOptions::deskew); null: each point's time from its
   * azimuth (OdometryOptions::sweep). */
  const std::vector<float>* times = nullptr;
  /** The motion T_{i-1}_i over one frame period to deskew with; null: not deskewed. */
  const Eigen::Matrix4d* motion_per_frame = nullptr;
  /** Weights (with the covariances and kd-tree it hands over); null: none. */
  PointWeightEstimation<PointT>* estimator = nullptr;
  /** The frame's number, for the error messages. */
  std::size_t index = 0;
};

/** Stages 1-3 of a frame: the scan deskewed, voxel-downsampled
 * (OdometryOptions::voxel_size) and weighed. Instantiated for pcl::PointXYZ and
 * pcl::PointXYZI.
 * \throws OdometryError naming the frame for a null scan, too few points left
 * (OdometryOptions::min_points) or a failed weight estimation */
template <typename PointT>
PreparedFrame<PointT> prepareFrame(const FrameInput<PointT>& in,
                                   const OdometryOptions& options,
                                   StageTimes& ms);

} // namespace odometry
} // namespace pcl_wgicp
