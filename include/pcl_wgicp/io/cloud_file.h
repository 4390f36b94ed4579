/*
 * pcl_wgicp — reading one cloud file, its format chosen by the extension.
 */
#pragma once

#include <pcl_wgicp/io/sequence_error.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <string>

namespace pcl_wgicp
{
namespace io
{

/** \brief Read one cloud by extension: .pcd (loadPcd), .ply (loadPly) or KITTI .bin
 * (loadKittiBin), case-insensitive.
 * \throws SequenceError naming the file, also for an unknown extension
 */
pcl::PointCloud<pcl::PointXYZI>::Ptr loadCloud(const std::string& path);

} // namespace io
} // namespace pcl_wgicp
