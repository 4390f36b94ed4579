/*
 * pcl_wgicp — KITTI pose files.
 *
 * A KITTI pose file holds one pose a line, 12 numbers, the row-major top 3×4 of a 4×4
 * rigid transform. Poses written by this project are lidar poses in frame 0's lidar
 * coordinates: p_0 = T_i · p_i. KITTI's published ground truth is in the left camera
 * frame; turn it into lidar poses with cameraToLidarPoses() and the calibration Tr
 * (velodyne → camera, kitti_calibration.h).
 */
#pragma once

#include <pcl_wgicp/io/sequence_error.h>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace io
{

/** \brief A list of 4×4 poses (double precision, aligned allocator for fixed-size Eigen
 * types). */
using PoseVector
    = std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>>;

/** \brief Read a KITTI pose file: one pose a line, 12 finite numbers (row-major 3×4).
 * Blank lines are allowed only at the end of the file.
 * \throws SequenceError naming the file and line for a wrong count, a non-number, a
 * non-finite value, or an empty file
 */
PoseVector loadKittiPoses(const std::string& path);

/** \brief Write poses in KITTI format (12 numbers a line, %.9e, the last row of each
 * matrix is not written). \throws SequenceError if the file cannot be written
 */
void saveKittiPoses(const std::string& path, const PoseVector& poses);

/** \brief Convert camera-frame poses (KITTI ground truth) to lidar-frame poses:
 * T_lidar_i = Tr⁻¹ · T_cam_i · Tr.
 * \param[in] camera_poses poses of the left camera in camera 0's frame
 * \param[in] velo_to_cam Tr, p_cam = Tr · p_velo
 */
PoseVector cameraToLidarPoses(const PoseVector& camera_poses,
                              const Eigen::Matrix4d& velo_to_cam);

} // namespace io
} // namespace pcl_wgicp
