#include <pcl_wgicp/io/ply_reader.h>

#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/ply_io.h>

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
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZI>);
  pcl::fromPCLPointCloud2(blob, *cloud);
  return cloud;
}

} // namespace io
} // namespace pcl_wgicp
