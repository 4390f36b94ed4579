/*
 * pcl_wgicp — reading PCD files into x, y, z, intensity with one clear error.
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

/** \brief Read a PCD file (ascii, binary or binary_compressed) into x, y, z, intensity.
 *
 * The header is parsed by pcl::PCDReader::readHeader; before PCL decodes the data, the
 * size of the data section is checked against the header, so a truncated or corrupt
 * file gives one clear error. A missing intensity field reads as 0. NaN coordinates are
 * legal in PCD and are kept (is_dense = false). \throws SequenceError naming the file
 * and the header line or byte offset of the problem
 */
pcl::PointCloud<pcl::PointXYZI>::Ptr loadPcd(const std::string& path);

} // namespace io
} // namespace pcl_wgicp
