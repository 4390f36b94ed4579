/*
 * pcl_wgicp — reading PCD files into x, y, z, intensity with one clear error.
 */
#pragma once

#include <pcl_wgicp/io/sequence_error.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace io
{

/** \brief A per-point time field of a scan, as stored (units as the sensor wrote them:
 * core::sweepTimesFromStamps turns them into seconds around the sweep's middle). */
struct PointTimes {
  std::string field;          ///< the field's name; empty when the cloud has none
  std::vector<double> values; ///< one per point, indexed like the cloud
};

/** \brief Whether a PCD field name is a per-point time: t, time, timestamp or
 * time_stamp (Ouster, Velodyne and Hesai drivers, LIO-SAM, FAST-LIO). */
bool isTimeField(const std::string& name);

/** \brief Read a PCD file (ascii, binary or binary_compressed) into x, y, z, intensity.
 *
 * The header is parsed by pcl::PCDReader::readHeader; before PCL decodes the data, the
 * size of the data section is checked against the header, so a truncated or corrupt
 * file gives one clear error. A missing intensity field reads as 0. NaN coordinates are
 * legal in PCD and are kept (is_dense = false). With `times`, the first field named as
 * isTimeField says is read too (none: times->field empty). \throws SequenceError naming
 * the file and the header line or byte offset of the problem
 */
pcl::PointCloud<pcl::PointXYZI>::Ptr loadPcd(const std::string& path,
                                             PointTimes* times = nullptr);

} // namespace io
} // namespace pcl_wgicp
