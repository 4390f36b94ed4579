#include <pcl_wgicp/io/cloud_file.h>
#include <pcl_wgicp/io/kitti_bin.h>
#include <pcl_wgicp/io/pcd_reader.h>
#include <pcl_wgicp/io/ply_reader.h>

#include <algorithm>
#include <cctype>
#include <filesystem>

namespace pcl_wgicp
{
namespace io
{

pcl::PointCloud<pcl::PointXYZI>::Ptr
loadCloud(const std::string& path)
{
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) {
    return static_cast<char>(std::tolower(c));
  });
  if (ext == ".pcd")
    return loadPcd(path);
  if (ext == ".ply")
    return loadPly(path);
  if (ext == ".bin")
    return loadKittiBin(path);
  throw SequenceError(path + ": unknown extension (use .pcd, .ply or KITTI .bin)");
}

} // namespace io
} // namespace pcl_wgicp
