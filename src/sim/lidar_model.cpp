#include <pcl_wgicp/core/angles.h>
#include <pcl_wgicp/sim/lidar_model.h>

#include <algorithm>
#include <cmath>

namespace pcl_wgicp
{
namespace sim
{

std::vector<double>
LidarModel::beamElevations() const
{
  std::vector<double> elevations;
  const int n = num_beams;
  if (hdl64_blocks && n >= 4 && n % 2 == 0 && max_elevation_deg > -8.33
      && min_elevation_deg < -8.83) {
    const int half = n / 2;
    for (int k = 0; k < half; ++k)
      elevations.push_back(
          (max_elevation_deg + (-8.33 - max_elevation_deg) * k / (half - 1))
          * core::kRadiansPerDegree);
    for (int k = 0; k < half; ++k)
      elevations.push_back((-8.83 + (min_elevation_deg + 8.83) * k / (half - 1))
                           * core::kRadiansPerDegree);
    return elevations;
  }
  for (int k = 0; k < n; ++k)
    elevations.push_back(
        (max_elevation_deg
         + (n > 1 ? (min_elevation_deg - max_elevation_deg) * k / (n - 1) : 0.0))
        * core::kRadiansPerDegree);
  return elevations;
}

int
LidarModel::numColumns() const
{
  return std::max(1, static_cast<int>(std::lround(360.0 / azimuth_step_deg)));
}

} // namespace sim
} // namespace pcl_wgicp
