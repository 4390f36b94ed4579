#include <pcl_wgicp/io/kitti_bin.h>

#include <pcl_wgicp/common/atomic_file.h>

#include "text_file.h"

#include <cmath>
#include <cstring>

namespace pcl_wgicp
{
namespace io
{

using detail::fail;
using detail::readWholeFile;

pcl::PointCloud<pcl::PointXYZI>::Ptr
loadKittiBin(const std::string& path)
{
  const std::string bytes = readWholeFile(path);
  if (bytes.size() % 16 != 0)
    fail(path,
         "size " + std::to_string(bytes.size())
             + " bytes is not a multiple of 16 (float32 x y z intensity); the last "
               "record "
               "starting at byte "
             + std::to_string(bytes.size() - bytes.size() % 16) + " is incomplete");
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZI>);
  const std::size_t n = bytes.size() / 16;
  cloud->resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    float v[4];
    std::memcpy(v, bytes.data() + 16 * i, 16);
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2])
        || !std::isfinite(v[3]))
      fail(path,
           "point " + std::to_string(i) + " at byte " + std::to_string(16 * i)
               + " has a non-finite value");
    pcl::PointXYZI& p = (*cloud)[i];
    p.x = v[0];
    p.y = v[1];
    p.z = v[2];
    p.intensity = v[3];
  }
  cloud->width = static_cast<std::uint32_t>(n);
  cloud->height = 1;
  cloud->is_dense = true;
  return cloud;
}

void
saveKittiBin(const std::string& path, const pcl::PointCloud<pcl::PointXYZI>& cloud)
{
  std::vector<float> data(4 * cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    data[4 * i + 0] = cloud[i].x;
    data[4 * i + 1] = cloud[i].y;
    data[4 * i + 2] = cloud[i].z;
    data[4 * i + 3] = cloud[i].intensity;
  }
  common::writeStreamAtomically<SequenceError>(
      path,
      [&](std::ostream& out) {
        out.write(reinterpret_cast<const char*>(data.data()),
                  static_cast<std::streamsize>(data.size() * sizeof(float)));
      },
      true);
}

} // namespace io
} // namespace pcl_wgicp
