// Small helpers shared by the registration tests: loading, downsampling, pose errors.
// Loading and downsampling are compiled once (tests/support), not in every test.
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Geometry>

#include <cmath>
#include <fstream>
#include <string>

namespace pcl_wgicp_test
{

/** A PCD file as a cloud (empty when it cannot be read). Compiled once, for
 * pcl::PointXYZ, in tests/support/registration_test_utils.cpp. */
template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr loadPcd(const std::string& path);

/** A voxel-grid-filtered copy of a cloud (pcl::VoxelGrid, cubic leaf). Compiled
 * once, for pcl::PointXYZ. */
template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr
voxelize(const typename pcl::PointCloud<PointT>::ConstPtr& cloud, float leaf);

/** A 4x4 matrix from a text file of 16 (or 12) whitespace-separated numbers. */
inline Eigen::Matrix4d
readMatrix4(const std::string& path)
{
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  std::ifstream in(path);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      if (!(in >> T(r, c)))
        return T;
  return T;
}

/** Translation error in metres between two poses. */
inline double
translationError(const Eigen::Matrix4d& A, const Eigen::Matrix4d& B)
{
  return (A.topRightCorner<3, 1>() - B.topRightCorner<3, 1>()).norm();
}

/** Rotation error in degrees between two poses. */
inline double
rotationErrorDeg(const Eigen::Matrix4d& A, const Eigen::Matrix4d& B)
{
  // atan2(sin, cos) from the skew and trace parts: accurate for small angles
  // and insensitive (to first order) to a slightly non-orthonormal rotation,
  // such as a float matrix, where acos((trace - 1) / 2) amplifies rounding.
  const Eigen::Matrix3d dR
      = A.topLeftCorner<3, 3>().transpose() * B.topLeftCorner<3, 3>();
  const Eigen::Vector3d axis(
      dR(2, 1) - dR(1, 2), dR(0, 2) - dR(2, 0), dR(1, 0) - dR(0, 1));
  return std::atan2(0.5 * axis.norm(), 0.5 * (dR.trace() - 1.0)) * 180.0 / M_PI;
}

/** A rigid transform from Euler angles (degrees, Z-Y-X) and a translation (metres). */
inline Eigen::Matrix4d
makePose(double yaw_deg, double pitch_deg, double roll_deg, const Eigen::Vector3d& t)
{
  const double d = M_PI / 180.0;
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>()
      = (Eigen::AngleAxisd(yaw_deg * d, Eigen::Vector3d::UnitZ())
         * Eigen::AngleAxisd(pitch_deg * d, Eigen::Vector3d::UnitY())
         * Eigen::AngleAxisd(roll_deg * d, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
  T.topRightCorner<3, 1>() = t;
  return T;
}

} // namespace pcl_wgicp_test
