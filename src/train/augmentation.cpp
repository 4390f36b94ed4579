// The training pairs' augmentation (trainer_impl.h).
#include "trainer_impl.h"

#include <cmath>

namespace pcl_wgicp
{
namespace train
{
namespace detail
{

Eigen::Matrix4d
yawMatrix(double angle)
{
  Eigen::Matrix4d R = Eigen::Matrix4d::Identity();
  R(0, 0) = std::cos(angle);
  R(0, 1) = -std::sin(angle);
  R(1, 0) = std::sin(angle);
  R(1, 1) = std::cos(angle);
  return R;
}

Cloud::Ptr
augmentCloud(const Cloud& cloud,
             const Eigen::Matrix4d& yaw,
             double dropout,
             double noise,
             std::mt19937& rng)
{
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  Cloud::Ptr out(new Cloud);
  out->reserve(cloud.size());
  const Eigen::Matrix3d R = yaw.topLeftCorner<3, 3>();
  for (const auto& p : cloud) {
    // Draw both numbers for every point so the stream does not depend on outcomes.
    const double u = uniform(rng);
    const double n = normal(rng);
    if (u < dropout)
      continue;
    Eigen::Vector3d q(p.x, p.y, p.z);
    const double range = q.norm();
    if (range > 1e-6)
      q *= 1.0 + noise * n / range;
    q = R * q;
    out->push_back(pcl::PointXYZ(static_cast<float>(q.x()),
                                 static_cast<float>(q.y()),
                                 static_cast<float>(q.z())));
  }
  out->width = static_cast<std::uint32_t>(out->size());
  out->height = 1;
  out->is_dense = true;
  return out;
}

} // namespace detail
} // namespace train
} // namespace pcl_wgicp
