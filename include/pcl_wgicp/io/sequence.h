/*
 * pcl_wgicp — lidar sequences on disk: KITTI .bin scans, PCD and PLY files, folders of
 * frames, KITTI pose and calibration files. This header includes the readers and
 * writers of all of them and names them in pcl_wgicp as well as in pcl_wgicp::io.
 *
 * Conventions. A KITTI pose file holds one pose a line, 12 numbers, the row-major top
 * 3×4 of a 4×4 rigid transform. Poses written by this project are lidar poses in frame
 * 0's lidar coordinates: p_0 = T_i · p_i. KITTI's published ground truth is in the left
 * camera frame; turn it into lidar poses with cameraToLidarPoses() and the calibration
 * Tr (velodyne → camera).
 */
#pragma once

#include <pcl_wgicp/io/cloud_file.h>
#include <pcl_wgicp/io/kitti_bin.h>
#include <pcl_wgicp/io/kitti_calibration.h>
#include <pcl_wgicp/io/kitti_poses.h>
#include <pcl_wgicp/io/lidar_sequence.h>
#include <pcl_wgicp/io/pcd_reader.h>
#include <pcl_wgicp/io/ply_reader.h>
#include <pcl_wgicp/io/sequence_error.h>

namespace pcl_wgicp
{

// The readers under their first names (before the io namespace).
using io::cameraToLidarPoses;
using io::kitti00VelodyneToCamera;
using io::LidarSequence;
using io::loadCloud;
using io::loadKittiBin;
using io::loadKittiCalibration;
using io::loadKittiPoses;
using io::loadPcd;
using io::loadPly;
using io::PoseVector;
using io::saveKittiBin;
using io::saveKittiPoses;
using io::SequenceError;

} // namespace pcl_wgicp
