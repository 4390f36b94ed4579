/*
 * pcl_wgicp — KITTI Velodyne scans: little-endian float32 records (x, y, z, intensity).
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

/** \brief Read a KITTI Velodyne scan: little-endian float32 records (x, y, z,
 * intensity). \param[in] path the .bin file \return the cloud, in file order, is_dense
 * = true \throws SequenceError if the file cannot be read, its size is not a multiple
 * of 16 bytes, or a value is not finite (with the byte offset of the first bad record)
 */
pcl::PointCloud<pcl::PointXYZI>::Ptr loadKittiBin(const std::string& path);

/** \brief Write a cloud as a KITTI Velodyne scan (float32 x, y, z, intensity, 16 bytes
 * a point). \throws SequenceError if the file cannot be written
 */
void saveKittiBin(const std::string& path,
                  const pcl::PointCloud<pcl::PointXYZI>& cloud);

} // namespace io
} // namespace pcl_wgicp
