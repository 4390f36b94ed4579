#include <pcl_wgicp/io/ply_reader.h>

#include "ply_header_check.h"
#include "text_file.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/conversions.h>
#include <pcl/io/ply_io.h>

#include <cstdint>
#include <filesystem>

namespace pcl_wgicp
{
namespace io
{

pcl::PointCloud<pcl::PointXYZI>::Ptr
loadPly(const std::string& path)
{
  if (!std::filesystem::is_regular_file(path))
    throw SequenceError(path + ": cannot open for reading");
  detail::checkPlyHeader(path, detail::readWholeFile(path));
  pcl::PCLPointCloud2 blob;
  if (pcl::io::loadPLYFile(path, blob) < 0)
    throw SequenceError(
        path + ": PCL could not read this PLY file (corrupt or unsupported)");
  for (pcl::PCLPointField& f : blob.fields)
    if (f.name == "scalar_intensity")
      f.name = "intensity";
  bool has_xyz = false;
  for (const pcl::PCLPointField& f : blob.fields)
    has_xyz = has_xyz || f.name == "x";
  if (!has_xyz)
    throw SequenceError(path + ": has no x, y, z vertex properties");
  // PCL's PLY reader can leave the data shorter than its own width x height x
  // point_step, and fromPCLPointCloud2 indexes an empty cloud: check both before
  // converting.
  const std::uint64_t n = static_cast<std::uint64_t>(blob.width) * blob.height;
  if (blob.data.size() < n * blob.point_step)
    throw SequenceError(path
                        + ": vertex data is shorter than the header's vertex count");
  for (const pcl::PCLPointField& f : blob.fields)
    if (f.offset + static_cast<std::uint64_t>(pcl::getFieldSize(f.datatype)) * f.count
        > blob.point_step)
      throw SequenceError(path + ": vertex property '" + f.name
                          + "' lies outside the vertex");
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZI>);
  if (n == 0)
    return cloud;
  pcl::fromPCLPointCloud2(blob, *cloud);
  return cloud;
}

} // namespace io
} // namespace pcl_wgicp
