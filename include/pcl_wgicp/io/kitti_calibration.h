/*
 * pcl_wgicp — KITTI calibration: the velodyne → camera transform Tr.
 */
#pragma once

#include <pcl_wgicp/io/sequence_error.h>

#include <Eigen/Core>

#include <string>

namespace pcl_wgicp
{
namespace io
{

/** \brief Read the velodyne → camera transform Tr (p_cam = Tr · p_velo) from a KITTI
 * calibration file: the odometry benchmark's `Tr:` line (12 numbers), or, failing that,
 * the raw data's calib_velo_to_cam.txt `R:` (9) and `T:` (3) lines. \throws
 * SequenceError when neither is present or a line is malformed
 */
Eigen::Matrix4d loadKittiCalibration(const std::string& path);

/** \brief Tr (velodyne → left camera) of KITTI odometry sequences 00–02 (from their
 * calib.txt). Sequences 04–10 use other calibrations: read theirs with
 * loadKittiCalibration().
 */
Eigen::Matrix4d kitti00VelodyneToCamera();

} // namespace io
} // namespace pcl_wgicp
