// Deskewing under constant velocity (core/deskew.h).

#include <pcl_wgicp/core/deskew.h>
#include <pcl_wgicp/core/se3.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace pcl_wgicp
{
namespace core
{

namespace
{

/** V(omega) of the SE(3) exponential: t = V v. */
Eigen::Matrix3d
leftJacobian(const Eigen::Vector3d& omega)
{
  const double theta = omega.norm();
  const Eigen::Matrix3d W = skew(omega);
  if (theta < 1e-6) // series to second order
    return Eigen::Matrix3d::Identity() + 0.5 * W + W * W / 6.0;
  const double t2 = theta * theta;
  return Eigen::Matrix3d::Identity() + (1.0 - std::cos(theta)) / t2 * W
         + (theta - std::sin(theta)) / (t2 * theta) * W * W;
}

} // namespace

double
sweepTime(double x, double y, const SweepModel& sweep)
{
  if (x == 0.0 && y == 0.0)
    return 0.0;
  // Azimuth swept from the reference direction, in the direction of rotation.
  double swept = std::atan2(y, x) - sweep.reference_azimuth;
  if (sweep.clockwise)
    swept = -swept;
  // Into [-pi, pi): a point half a turn away is taken at the start of the sweep.
  swept = std::remainder(swept, 2.0 * M_PI);
  if (swept >= M_PI)
    swept -= 2.0 * M_PI;
  return swept / (2.0 * M_PI) * sweep.period;
}

SweepMotion::SweepMotion(const Eigen::Matrix4d& relative,
                         double frame_period,
                         const SweepModel& sweep,
                         int bins)
    : sweep_(sweep), frame_period_(frame_period)
{
  if (!relative.allFinite() || !(frame_period > 0.0) || !(sweep.period > 0.0)
      || !std::isfinite(sweep.reference_azimuth) || bins < 1)
    throw std::invalid_argument("SweepMotion: a finite relative pose, periods > 0 and "
                                "at least one bin are required");
  const Eigen::Vector3d omega = logSO3(relative.topLeftCorner<3, 3>());
  twist_.head<3>() = omega;
  twist_.tail<3>() = leftJacobian(omega).inverse() * relative.topRightCorner<3, 1>();
  table_.resize(static_cast<std::size_t>(bins));
  for (int b = 0; b < bins; ++b) {
    const double tau = ((b + 0.5) / bins - 0.5) * sweep.period; // bin centre
    table_[b] = at(tau).topRows<3>().cast<float>();
  }
}

Eigen::Matrix4d
SweepMotion::at(double tau) const
{
  const double s = tau / frame_period_;
  const Eigen::Vector3d omega = s * twist_.head<3>();
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = expSO3(omega);
  T.topRightCorner<3, 1>() = leftJacobian(omega) * (s * twist_.tail<3>());
  return T;
}

void
SweepMotion::apply(float& x, float& y, float& z) const
{
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
    return;
  const double tau = sweepTime(x, y, sweep_);
  const int bins = static_cast<int>(table_.size());
  const int b = std::min(
      bins - 1, std::max(0, static_cast<int>((tau / sweep_.period + 0.5) * bins)));
  const Eigen::Matrix<float, 3, 4>& M = table_[b];
  const Eigen::Vector3f p(x, y, z);
  const Eigen::Vector3f q = M.leftCols<3>() * p + M.col(3);
  x = q.x();
  y = q.y();
  z = q.z();
}

void
SweepMotion::applyAt(double tau, float& x, float& y, float& z) const
{
  if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z))
    return;
  if (!std::isfinite(tau)) {
    apply(x, y, z);
    return;
  }
  const int bins = static_cast<int>(table_.size());
  const double position = (tau / sweep_.period + 0.5) * bins;
  Eigen::Matrix<float, 3, 4> M;
  if (position >= 0.0 && position < bins)
    M = table_[static_cast<int>(position)];
  else // outside the tabulated sweep (a lidar slower than the model): exactly
    M = at(tau).topRows<3>().cast<float>();
  const Eigen::Vector3f q = M.leftCols<3>() * Eigen::Vector3f(x, y, z) + M.col(3);
  x = q.x();
  y = q.y();
  z = q.z();
}

std::vector<float>
sweepTimesFromStamps(const std::vector<double>& stamps)
{
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const double t : stamps)
    if (std::isfinite(t)) {
      lo = std::min(lo, t);
      hi = std::max(hi, t);
    }
  if (!(hi > lo))
    return {};
  const double span = hi - lo;
  // The unit from the span of one sweep (0.05-0.2 s): seconds, ms, us or ns.
  const double scale = span < 10.0 ? 1.0 : span < 1e4 ? 1e-3 : span < 1e7 ? 1e-6 : 1e-9;
  if (span * scale > 1.0)
    throw std::invalid_argument("sweepTimesFromStamps: the per-point times span "
                                + std::to_string(span * scale)
                                + " s, more than one sweep");
  const double middle = 0.5 * (lo + hi);
  std::vector<float> tau(stamps.size());
  for (std::size_t i = 0; i < stamps.size(); ++i)
    tau[i] = std::isfinite(stamps[i]) ? static_cast<float>((stamps[i] - middle) * scale)
                                      : std::numeric_limits<float>::quiet_NaN();
  return tau;
}

} // namespace core
} // namespace pcl_wgicp
