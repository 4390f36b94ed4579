#include <pcl_wgicp/core/angles.h>
#include <pcl_wgicp/eval/odometry_metrics.h>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

namespace pcl_wgicp
{
namespace
{

void
checkSameLength(const PoseVector& reference,
                const PoseVector& estimate,
                const char* who)
{
  if (reference.size() != estimate.size())
    throw std::invalid_argument(std::string("pcl_wgicp::") + who + ": reference has "
                                + std::to_string(reference.size()) + " poses, estimate "
                                + std::to_string(estimate.size()));
}

/** The devkit's rotationError: float arithmetic on the diagonal, clamped acos. */
float
devkitRotationError(const Eigen::Matrix4d& pose_error)
{
  const float a = static_cast<float>(pose_error(0, 0));
  const float b = static_cast<float>(pose_error(1, 1));
  const float c = static_cast<float>(pose_error(2, 2));
  const float d = 0.5f * (a + b + c - 1.0f);
  return std::acos(std::max(std::min(d, 1.0f), -1.0f));
}

float
devkitTranslationError(const Eigen::Matrix4d& pose_error)
{
  const float dx = static_cast<float>(pose_error(0, 3));
  const float dy = static_cast<float>(pose_error(1, 3));
  const float dz = static_cast<float>(pose_error(2, 3));
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

/** Angle of a rotation matrix in radians, accurate for small angles as well. */
double
rotationAngle(const Eigen::Matrix3d& R)
{
  const Eigen::Vector3d axis(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  return std::atan2(0.5 * axis.norm(), 0.5 * (R.trace() - 1.0));
}

Eigen::Matrix4d
rigidInverse(const Eigen::Matrix4d& T)
{
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.topLeftCorner<3, 3>() = T.topLeftCorner<3, 3>().transpose();
  inv.topRightCorner<3, 1>() = -inv.topLeftCorner<3, 3>() * T.topRightCorner<3, 1>();
  return inv;
}

} // namespace

std::vector<double>
kittiSegmentLengths()
{
  return { 100.0, 200.0, 300.0, 400.0, 500.0, 600.0, 700.0, 800.0 };
}

std::vector<double>
shortSegmentLengths()
{
  std::vector<double> lengths;
  for (int l = 5; l <= 50; l += 5)
    lengths.push_back(l);
  return lengths;
}

std::vector<float>
trajectoryDistances(const PoseVector& poses)
{
  std::vector<float> dist;
  if (poses.empty())
    return dist;
  dist.push_back(0.0f);
  for (std::size_t i = 1; i < poses.size(); ++i) {
    const float dx = static_cast<float>(poses[i - 1](0, 3) - poses[i](0, 3));
    const float dy = static_cast<float>(poses[i - 1](1, 3) - poses[i](1, 3));
    const float dz = static_cast<float>(poses[i - 1](2, 3) - poses[i](2, 3));
    dist.push_back(dist[i - 1] + std::sqrt(dx * dx + dy * dy + dz * dz));
  }
  return dist;
}

long
lastFrameFromSegmentLength(const std::vector<float>& dist,
                           std::size_t first_frame,
                           float length)
{
  for (std::size_t i = first_frame; i < dist.size(); ++i)
    if (dist[i] > dist[first_frame] + length)
      return static_cast<long>(i);
  return -1;
}

std::vector<SegmentError>
computeSegmentErrors(const PoseVector& reference,
                     const PoseVector& estimate,
                     const std::vector<double>& lengths,
                     std::size_t step_size)
{
  checkSameLength(reference, estimate, "computeSegmentErrors");
  if (step_size == 0)
    throw std::invalid_argument(
        "pcl_wgicp::computeSegmentErrors: step_size must be positive");
  std::vector<SegmentError> errors;
  const std::vector<float> dist = trajectoryDistances(reference);
  for (std::size_t first = 0; first < reference.size(); first += step_size) {
    for (const double length_d : lengths) {
      const float length = static_cast<float>(length_d);
      const long last = lastFrameFromSegmentLength(dist, first, length);
      if (last == -1)
        continue;
      // The devkit inverts with a general matrix inverse; poses are rigid to the
      // printed precision, and a general inverse keeps non-rigid input behaving the
      // same way.
      const Eigen::Matrix4d delta_ref = reference[first].inverse() * reference[last];
      const Eigen::Matrix4d delta_est = estimate[first].inverse() * estimate[last];
      const Eigen::Matrix4d pose_error = delta_est.inverse() * delta_ref;
      const float r_err = devkitRotationError(pose_error);
      const float t_err = devkitTranslationError(pose_error);
      const float num_frames = static_cast<float>(last - static_cast<long>(first) + 1);
      SegmentError e;
      e.first_frame = first;
      e.last_frame = static_cast<std::size_t>(last);
      e.length = length;
      e.rotation_error = r_err / length;
      e.translation_error = t_err / length;
      e.speed = static_cast<float>(length / (0.1 * num_frames));
      errors.push_back(e);
    }
  }
  return errors;
}

DriftMetrics
averageSegmentErrors(const std::vector<SegmentError>& errors)
{
  DriftMetrics metrics;
  metrics.num_segments = errors.size();
  if (errors.empty()) {
    metrics.translation_percent = std::numeric_limits<double>::quiet_NaN();
    metrics.rotation_deg_per_100m = std::numeric_limits<double>::quiet_NaN();
    return metrics;
  }
  float t_err = 0.0f, r_err = 0.0f; // the devkit sums in float
  for (const SegmentError& e : errors) {
    t_err += static_cast<float>(e.translation_error);
    r_err += static_cast<float>(e.rotation_error);
  }
  const float num = static_cast<float>(errors.size());
  metrics.translation_percent = 100.0 * static_cast<double>(t_err / num);
  metrics.rotation_deg_per_100m
      = 100.0 * core::radToDeg(static_cast<double>(r_err / num));
  return metrics;
}

DriftMetrics
computeKittiDrift(const PoseVector& reference, const PoseVector& estimate)
{
  return averageSegmentErrors(
      computeSegmentErrors(reference, estimate, kittiSegmentLengths(), 10));
}

DriftMetrics
computeSegmentDrift(const PoseVector& reference,
                    const PoseVector& estimate,
                    const std::vector<double>& lengths,
                    std::size_t step_size)
{
  return averageSegmentErrors(
      computeSegmentErrors(reference, estimate, lengths, step_size));
}

PoseError
computePoseError(const Eigen::Matrix4d& reference, const Eigen::Matrix4d& estimate)
{
  const Eigen::Matrix4d error = rigidInverse(reference) * estimate;
  PoseError e;
  e.translation_m = error.topRightCorner<3, 1>().norm();
  e.rotation_deg = core::radToDeg(rotationAngle(error.topLeftCorner<3, 3>()));
  return e;
}

RelativePoseErrors
computeRelativePoseErrors(const PoseVector& reference, const PoseVector& estimate)
{
  checkSameLength(reference, estimate, "computeRelativePoseErrors");
  RelativePoseErrors rpe;
  for (std::size_t i = 1; i < reference.size(); ++i) {
    const PoseError e = computePoseError(rigidInverse(reference[i - 1]) * reference[i],
                                         rigidInverse(estimate[i - 1]) * estimate[i]);
    rpe.translation_m.push_back(e.translation_m);
    rpe.rotation_deg.push_back(e.rotation_deg);
  }
  return rpe;
}

double
computeAbsoluteTrajectoryError(const PoseVector& reference,
                               const PoseVector& estimate,
                               AteAlignment alignment)
{
  checkSameLength(reference, estimate, "computeAbsoluteTrajectoryError");
  if (reference.empty())
    return std::numeric_limits<double>::quiet_NaN();
  const Eigen::Index n = static_cast<Eigen::Index>(reference.size());
  Eigen::Matrix3Xd ref(3, n), est(3, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    ref.col(i) = reference[i].topRightCorner<3, 1>();
    est.col(i) = estimate[i].topRightCorner<3, 1>();
  }
  if (alignment == AteAlignment::RIGID && n >= 3) {
    const Eigen::Matrix4d T = Eigen::umeyama(est, ref, false);
    est = (T.topLeftCorner<3, 3>() * est).colwise() + T.topRightCorner<3, 1>();
  } else if (alignment
             == AteAlignment::RIGID) // too few points for a rotation: translate only
    est = est.colwise() + (ref.rowwise().mean() - est.rowwise().mean());
  return std::sqrt((ref - est).colwise().squaredNorm().mean());
}

ErrorSummary
summarizeErrors(const std::vector<double>& errors)
{
  ErrorSummary s;
  s.count = errors.size();
  if (errors.empty()) {
    s.mean = s.median = s.rmse = s.max = std::numeric_limits<double>::quiet_NaN();
    return s;
  }
  double sum = 0.0, sum_sq = 0.0;
  for (const double e : errors) {
    sum += e;
    sum_sq += e * e;
  }
  std::vector<double> sorted = errors;
  std::sort(sorted.begin(), sorted.end());
  const std::size_t n = sorted.size();
  s.mean = sum / static_cast<double>(n);
  s.rmse = std::sqrt(sum_sq / static_cast<double>(n));
  s.median = n % 2 ? sorted[n / 2] : 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]);
  s.max = sorted.back();
  return s;
}

PairedDifference
pairedDifference(const std::vector<double>& a,
                 const std::vector<double>& b,
                 int resamples,
                 unsigned seed)
{
  if (a.size() != b.size())
    throw std::invalid_argument("pairedDifference: " + std::to_string(a.size())
                                + " values against " + std::to_string(b.size()));
  if (resamples < 1)
    throw std::invalid_argument("pairedDifference: resamples must be at least 1");
  std::vector<double> d;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (std::isfinite(a[i]) && std::isfinite(b[i]))
      d.push_back(a[i] - b[i]);
  PairedDifference out;
  out.count = d.size();
  if (d.empty()) {
    out.mean = out.median = out.low = out.high
        = std::numeric_limits<double>::quiet_NaN();
    return out;
  }
  const ErrorSummary summary = summarizeErrors(d);
  out.mean = summary.mean;
  out.median = summary.median;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, d.size() - 1);
  std::vector<double> means(static_cast<std::size_t>(resamples));
  for (double& m : means) {
    double sum = 0.0;
    for (std::size_t k = 0; k < d.size(); ++k)
      sum += d[pick(rng)];
    m = sum / static_cast<double>(d.size());
  }
  std::sort(means.begin(), means.end());
  auto percentile = [&](double q) {
    const double position = q * static_cast<double>(means.size() - 1);
    const std::size_t below = static_cast<std::size_t>(std::floor(position));
    const std::size_t above = std::min(below + 1, means.size() - 1);
    const double f = position - static_cast<double>(below);
    return (1.0 - f) * means[below] + f * means[above];
  };
  out.low = percentile(0.025);
  out.high = percentile(0.975);
  return out;
}

} // namespace pcl_wgicp
