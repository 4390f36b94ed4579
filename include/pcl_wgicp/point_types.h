/**
 * Point types carrying a per-point weight in [0, 1].
 *
 * A cloud of any of these types gives its weights to
 * WeightedGeneralizedIterativeClosestPoint automatically (the `weight` field is
 * detected with pcl::traits::has_field), and PointWeight is what
 * PointWeightEstimation writes.
 */
#pragma once

#include <pcl/point_types.h>
#include <pcl/register_point_struct.h>

#include <ostream>

namespace pcl_wgicp
{

/** \brief A single per-point weight in [0, 1] (NaN for an invalid point). */
struct EIGEN_ALIGN16 PointWeight {
  float weight;
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

/** \brief A 3D point with a weight in [0, 1]. */
struct EIGEN_ALIGN16 PointXYZW {
  PCL_ADD_POINT4D; // x, y, z and the padding data[3]
  float weight;
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

/** \brief A 3D point with intensity and a weight in [0, 1]. */
struct EIGEN_ALIGN16 PointXYZIW {
  PCL_ADD_POINT4D;
  float intensity;
  float weight;
  PCL_MAKE_ALIGNED_OPERATOR_NEW
};

inline std::ostream&
operator<<(std::ostream& os, const PointWeight& p)
{
  return os << "(" << p.weight << ")";
}

inline std::ostream&
operator<<(std::ostream& os, const PointXYZW& p)
{
  return os << "(" << p.x << "," << p.y << "," << p.z << " - " << p.weight << ")";
}

inline std::ostream&
operator<<(std::ostream& os, const PointXYZIW& p)
{
  return os << "(" << p.x << "," << p.y << "," << p.z << " - " << p.intensity << " - "
            << p.weight << ")";
}

} // namespace pcl_wgicp

// clang-format off
POINT_CLOUD_REGISTER_POINT_STRUCT(pcl_wgicp::PointWeight,
                                  (float, weight, weight))
POINT_CLOUD_REGISTER_POINT_STRUCT(pcl_wgicp::PointXYZW,
                                  (float, x, x)
                                  (float, y, y)
                                  (float, z, z)
                                  (float, weight, weight))
POINT_CLOUD_REGISTER_POINT_STRUCT(pcl_wgicp::PointXYZIW,
                                  (float, x, x)
                                  (float, y, y)
                                  (float, z, z)
                                  (float, intensity, intensity)
                                  (float, weight, weight))
// clang-format on
