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

/** Stages 1-3 of a frame: the scan deskewed with the motion per frame period
 * `motion_per_frame` (T_{i-1}_i; null: not deskewed) and the per-point `times` (null:
 * by azimuth, OdometryOptions::sweep), voxel-downsampled (OdometryOptions::voxel_size),
 * and weighed by `estimator` (null: no weights), which also hands over its covariances
 * and kd-tree. Instantiated for pcl::PointXYZ and pcl::PointXYZI. \throws OdometryError
 * naming frame `index` for a null scan, too few points left
 * (OdometryOptions::min_points) or a failed weight estimation */
template <typename PointT>
PreparedFrame<PointT>
prepareFrame(const typename pcl::PointCloud<PointT>::ConstPtr& scan,
             const std::vector<float>* times,
             const Eigen::Matrix4d* motion_per_frame,
             const OdometryOptions& options,
             PointWeightEstimation<PointT>* estimator,
             std::size_t index,
             StageTimes& ms);

} // namespace odometry
} // namespace pcl_wgicp
