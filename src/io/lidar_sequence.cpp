#include <pcl_wgicp/io/cloud_file.h>
#include <pcl_wgicp/io/kitti_bin.h>
#include <pcl_wgicp/io/lidar_sequence.h>
#include <pcl_wgicp/io/pcd_reader.h>

#include "text_file.h"

#include <algorithm>
#include <cctype>
#include <filesystem>

namespace pcl_wgicp
{
namespace io
{

namespace fs = std::filesystem;
using detail::fail;

LidarSequence::LidarSequence(const std::string& folder)
{
  fs::path dir(folder);
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    fail(folder, "is not a folder");
  for (const char* sub : { "velodyne", "pcd" })
    if (fs::is_directory(dir / sub, ec)) {
      dir /= sub;
      break;
    }
  std::vector<std::string> pcd, bin;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file(ec))
      continue;
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) {
      return static_cast<char>(std::tolower(c));
    });
    if (ext == ".pcd")
      pcd.push_back(entry.path().string());
    else if (ext == ".bin")
      bin.push_back(entry.path().string());
  }
  if (ec)
    fail(dir.string(), "cannot list folder (" + ec.message() + ")");
  if (!pcd.empty() && !bin.empty())
    fail(dir.string(), "holds both .pcd and .bin files; point to one kind");
  if (pcd.empty() && bin.empty())
    fail(dir.string(), "holds no .pcd or .bin frames");
  folder_ = dir.string();
  format_ = pcd.empty() ? Format::KITTI_BIN : Format::PCD;
  frame_paths_ = pcd.empty() ? bin : pcd;
  std::sort(frame_paths_.begin(), frame_paths_.end());
}

pcl::PointCloud<pcl::PointXYZI>::Ptr
LidarSequence::load(std::size_t i, PointTimes* times) const
{
  if (times) {
    times->field.clear();
    times->values.clear();
  }
  if (i >= frame_paths_.size())
    throw std::out_of_range("pcl_wgicp::LidarSequence::load: frame " + std::to_string(i)
                            + " of a " + std::to_string(frame_paths_.size())
                            + "-frame sequence");
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud = format_ == Format::PCD
                                                   ? loadPcd(frame_paths_[i], times)
                                                   : loadKittiBin(frame_paths_[i]);
  cloud->header.seq = static_cast<std::uint32_t>(i);
  cloud->header.frame_id = "velodyne";
  return cloud;
}

} // namespace io
} // namespace pcl_wgicp
