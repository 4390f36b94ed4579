/*
 * pcl_wgicp — reading PLY files into x, y, z, intensity.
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

/** \brief Read a PLY file into x, y, z, intensity (intensity from an `intensity` or
 * `scalar_intensity` vertex property, else 0).
 * \throws SequenceError naming the file when it is missing, unreadable or has no x, y,
 * z
 */
pcl::PointCloud<pcl::PointXYZI>::Ptr loadPly(const std::string& path);

} // namespace io
} // namespace pcl_wgicp
