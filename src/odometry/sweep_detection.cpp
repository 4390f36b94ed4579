// Whether a cloud is one raw revolution of a spinning lidar (odometry/odometry.h).
#include <pcl_wgicp/odometry/odometry.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace pcl_wgicp
{
namespace odometry
{

template <typename PointT>
bool
looksLikeSpinningSweep(const pcl::PointCloud<PointT>& cloud)
{
  constexpr std::size_t kMinPoints = 10000;
  constexpr int kMinSectors = 350;
  if (cloud.size() < kMinPoints)
    return false;
  std::vector<char> sector(360, 0);
  std::size_t finite = 0;
  for (const PointT& p : cloud) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      continue;
    ++finite;
    const double h2 = static_cast<double>(p.x) * p.x + static_cast<double>(p.y) * p.y;
    if (h2 < 1.0)
      continue;
    const double degrees = std::atan2(p.y, p.x) * (180.0 / M_PI) + 180.0;
    sector[std::min(359, std::max(0, static_cast<int>(degrees)))] = 1;
  }
  return finite >= kMinPoints
         && std::count(sector.begin(), sector.end(), 1) >= kMinSectors;
}

template bool looksLikeSpinningSweep(const pcl::PointCloud<pcl::PointXYZ>&);
template bool looksLikeSpinningSweep(const pcl::PointCloud<pcl::PointXYZI>&);

} // namespace odometry
} // namespace pcl_wgicp
