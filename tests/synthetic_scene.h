// A small synthetic street for registration tests: ground, three walls, a pole
// and a car-sized box that can move on its own (a "passing car").
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>

#include <random>
#include <vector>

namespace pcl_wgicp_test
{

struct SyntheticScan {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud{ new pcl::PointCloud<pcl::PointXYZ> };
  std::vector<char> is_car; ///< 1 for points on the moving box
};

/** Points of the static scene plus a box at car_offset, sampled at random
 * (seeded), with Gaussian noise, then expressed in a sensor frame by
 * sensor_from_world. */
inline SyntheticScan
makeStreetScan(unsigned seed,
               const Eigen::Matrix4d& sensor_from_world,
               const Eigen::Vector3d& car_offset,
               double noise = 0.01,
               int points_per_surface = 1500)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> n(0.0, noise);
  SyntheticScan scan;
  auto add = [&](const Eigen::Vector3d& p, bool car) {
    const Eigen::Vector3d jitter(n(rng), n(rng), n(rng));
    const Eigen::Vector4d q = sensor_from_world * (p + jitter).homogeneous();
    scan.cloud->push_back(pcl::PointXYZ(static_cast<float>(q.x()),
                                        static_cast<float>(q.y()),
                                        static_cast<float>(q.z())));
    scan.is_car.push_back(car ? 1 : 0);
  };
  // Ground with a gentle slope, three walls and a pole: well conditioned in 6 DoF.
  for (int k = 0; k < points_per_surface; ++k) {
    const double x = -12 + 24 * u(rng), y = -12 + 24 * u(rng);
    add(Eigen::Vector3d(x, y, 0.02 * x), false);
    add(Eigen::Vector3d(12.0, -12 + 24 * u(rng), 4 * u(rng)), false);
    add(Eigen::Vector3d(-12 + 24 * u(rng), 12.0, 4 * u(rng)), false);
    add(Eigen::Vector3d(
            -12.0 + 0.3 * std::sin(3 * u(rng)), -12 + 24 * u(rng), 4 * u(rng)),
        false);
  }
  for (int k = 0; k < points_per_surface / 5; ++k) {
    const double a = 2 * M_PI * u(rng);
    add(Eigen::Vector3d(4 + 0.15 * std::cos(a), 5 + 0.15 * std::sin(a), 5 * u(rng)),
        false);
  }
  // The car: a 4 x 2 x 1.5 m box, all faces but the bottom.
  const Eigen::Vector3d c = Eigen::Vector3d(-2.0, -4.0, 0.75) + car_offset;
  for (int k = 0; k < points_per_surface; ++k) {
    const double a = u(rng), b = u(rng);
    switch (k % 5) {
    case 0:
      add(c + Eigen::Vector3d(-2 + 4 * a, -1 + 2 * b, 0.75), true);
      break;
    case 1:
      add(c + Eigen::Vector3d(-2 + 4 * a, -1.0, -0.75 + 1.5 * b), true);
      break;
    case 2:
      add(c + Eigen::Vector3d(-2 + 4 * a, 1.0, -0.75 + 1.5 * b), true);
      break;
    case 3:
      add(c + Eigen::Vector3d(-2.0, -1 + 2 * a, -0.75 + 1.5 * b), true);
      break;
    default:
      add(c + Eigen::Vector3d(2.0, -1 + 2 * a, -0.75 + 1.5 * b), true);
      break;
    }
  }
  return scan;
}

} // namespace pcl_wgicp_test
