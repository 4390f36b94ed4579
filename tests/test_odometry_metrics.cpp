// Tests for pcl_wgicp/eval/odometry_metrics.h: devkit drift, short segments, RPE, ATE.
#include <pcl_wgicp/eval/odometry_metrics.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>

// This file's own namespace: the unity build compiles several test files together.
namespace test_odometry_metrics
{

using pcl_wgicp::PoseVector;

namespace
{

Eigen::Matrix4d
pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t)
{
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}

Eigen::Matrix3d
rotZ(double angle)
{
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

/** n frames 1 m apart along x. */
PoseVector
straightLine(std::size_t n, double step = 1.0)
{
  PoseVector poses;
  for (std::size_t i = 0; i < n; ++i)
    poses.push_back(
        pose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(step * i, 0.0, 0.0)));
  return poses;
}

/** Deterministic uniform numbers in [-1, 1) (no <random> distributions: portable). */
class Uniform
{
public:
  explicit Uniform(std::uint64_t seed) : state_(seed) {}
  double operator()()
  {
    state_ += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * 0x1.0p-52 - 1.0;
  }

private:
  std::uint64_t state_;
};

Eigen::Matrix3d
smallRotation(Uniform& u, double scale)
{
  const Eigen::Vector3d w(scale * u(), scale * u(), scale * u());
  return Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
}

/** A curvy drive: about 1 m a frame, slowly turning, with small pitch and roll. */
PoseVector
curvyDrive(std::size_t n, std::uint64_t seed)
{
  Uniform u(seed);
  PoseVector poses{ Eigen::Matrix4d::Identity() };
  double yaw_rate = 0.0;
  for (std::size_t i = 1; i < n; ++i) {
    yaw_rate = 0.95 * yaw_rate + 0.004 * u();
    const Eigen::Matrix3d R = rotZ(yaw_rate) * smallRotation(u, 0.002);
    const Eigen::Vector3d t(0.9 + 0.2 * u(), 0.02 * u(), 0.01 * u());
    poses.push_back(poses.back() * pose(R, t));
  }
  return poses;
}

/** The estimate of a drive: each relative motion perturbed a little (drift
 * accumulates). */
PoseVector
noisyEstimate(const PoseVector& reference, std::uint64_t seed)
{
  Uniform u(seed);
  PoseVector estimate{ reference[0] };
  for (std::size_t i = 1; i < reference.size(); ++i) {
    const Eigen::Matrix4d delta = reference[i - 1].inverse() * reference[i];
    const Eigen::Matrix4d noise = pose(
        smallRotation(u, 0.001), Eigen::Vector3d(0.01 * u(), 0.01 * u(), 0.005 * u()));
    estimate.push_back(estimate.back() * delta * noise);
  }
  return estimate;
}

// ---- the devkit, transcribed (devkit/cpp/evaluate_odometry.cpp), for comparison
// -----------

namespace devkit
{

struct errors {
  int32_t first_frame;
  float r_err, t_err, len, speed;
  errors(int32_t first_frame, float r_err, float t_err, float len, float speed)
      : first_frame(first_frame), r_err(r_err), t_err(t_err), len(len), speed(speed)
  {
  }
};

float lengths[] = { 100, 200, 300, 400, 500, 600, 700, 800 };
int32_t num_lengths = 8;

std::vector<float>
trajectoryDistances(const PoseVector& poses)
{
  std::vector<float> dist;
  dist.push_back(0);
  for (int32_t i = 1; i < static_cast<int32_t>(poses.size()); i++) {
    Eigen::Matrix4d P1 = poses[i - 1];
    Eigen::Matrix4d P2 = poses[i];
    float dx = P1(0, 3) - P2(0, 3);
    float dy = P1(1, 3) - P2(1, 3);
    float dz = P1(2, 3) - P2(2, 3);
    dist.push_back(dist[i - 1] + std::sqrt(dx * dx + dy * dy + dz * dz));
  }
  return dist;
}

int32_t
lastFrameFromSegmentLength(std::vector<float>& dist, int32_t first_frame, float len)
{
  for (int32_t i = first_frame; i < static_cast<int32_t>(dist.size()); i++)
    if (dist[i] > dist[first_frame] + len)
      return i;
  return -1;
}

inline float
rotationError(Eigen::Matrix4d& pose_error)
{
  float a = pose_error(0, 0);
  float b = pose_error(1, 1);
  float c = pose_error(2, 2);
  float d = 0.5 * (a + b + c - 1.0);
  return std::acos(std::max(std::min(d, 1.0f), -1.0f));
}

inline float
translationError(Eigen::Matrix4d& pose_error)
{
  float dx = pose_error(0, 3);
  float dy = pose_error(1, 3);
  float dz = pose_error(2, 3);
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

std::vector<errors>
calcSequenceErrors(const PoseVector& poses_gt, const PoseVector& poses_result)
{
  std::vector<errors> err;
  int32_t step_size = 10;
  std::vector<float> dist = trajectoryDistances(poses_gt);
  for (int32_t first_frame = 0; first_frame < static_cast<int32_t>(poses_gt.size());
       first_frame += step_size) {
    for (int32_t i = 0; i < num_lengths; i++) {
      float len = lengths[i];
      int32_t last_frame = lastFrameFromSegmentLength(dist, first_frame, len);
      if (last_frame == -1)
        continue;
      Eigen::Matrix4d pose_delta_gt
          = poses_gt[first_frame].inverse() * poses_gt[last_frame];
      Eigen::Matrix4d pose_delta_result
          = poses_result[first_frame].inverse() * poses_result[last_frame];
      Eigen::Matrix4d pose_error = pose_delta_result.inverse() * pose_delta_gt;
      float r_err = rotationError(pose_error);
      float t_err = translationError(pose_error);
      float num_frames = (float)(last_frame - first_frame + 1);
      float speed = len / (0.1 * num_frames);
      err.push_back(errors(first_frame, r_err / len, t_err / len, len, speed));
    }
  }
  return err;
}

/** saveStats: plain float means of t_err and r_err. */
void
stats(const std::vector<errors>& err, float& t_err, float& r_err)
{
  t_err = 0;
  r_err = 0;
  for (const errors& e : err) {
    t_err += e.t_err;
    r_err += e.r_err;
  }
  float num = err.size();
  t_err /= num;
  r_err /= num;
}

} // namespace devkit

// For a 900 m line, 1 m a frame, starts every 10 frames: a segment of L metres ends at
// frame first + L + 1 (distances must exceed L) and fits for first ≤ 899 − L, so L =
// 100 … 800 have 80, 70, …, 10 starts (360 segments). With a length-proportional error
// e·(L+1) per segment the mean of e·(L+1)/L is e·(1 + Σ count_L / L / 360).
const double kCountOverLength = 80.0 / 100 + 70.0 / 200 + 60.0 / 300 + 50.0 / 400
                                + 40.0 / 500 + 30.0 / 600 + 20.0 / 700 + 10.0 / 800;

} // namespace

TEST(OdometryMetrics, StraightLineScaleErrorGivesKnownTranslationDrift)
{
  const PoseVector reference = straightLine(901);
  PoseVector estimate = reference;
  for (Eigen::Matrix4d& T : estimate)
    T(0, 3) *= 1.02; // 2 % too long
  const auto segments = pcl_wgicp::computeSegmentErrors(
      reference, estimate, pcl_wgicp::kittiSegmentLengths());
  ASSERT_EQ(segments.size(), 360u);
  EXPECT_EQ(segments.front().first_frame, 0u);
  EXPECT_EQ(segments.front().last_frame, 101u);
  EXPECT_NEAR(segments.front().translation_error, 0.02 * 101.0 / 100.0, 1e-6);
  const pcl_wgicp::DriftMetrics drift
      = pcl_wgicp::computeKittiDrift(reference, estimate);
  EXPECT_EQ(drift.num_segments, 360u);
  EXPECT_NEAR(drift.translation_percent, 2.0 * (1.0 + kCountOverLength / 360.0), 1e-4);
  EXPECT_LT(drift.rotation_deg_per_100m, 1e-6);
}

TEST(OdometryMetrics, ConstantYawDriftGivesKnownRotationDrift)
{
  const PoseVector reference = straightLine(901);
  const double delta = 1e-3; // rad of extra yaw per frame
  PoseVector estimate{ Eigen::Matrix4d::Identity() };
  for (std::size_t i = 1; i < reference.size(); ++i)
    estimate.push_back(estimate.back()
                       * pose(rotZ(delta), Eigen::Vector3d(1.0, 0.0, 0.0)));
  const pcl_wgicp::DriftMetrics drift
      = pcl_wgicp::computeKittiDrift(reference, estimate);
  ASSERT_EQ(drift.num_segments, 360u);
  // A segment of L+1 frames turns by (L+1)·δ: r_err = δ (L+1) / L.
  const double expected_deg_per_100m
      = delta * 180.0 / M_PI * 100.0 * (1.0 + kCountOverLength / 360.0);
  EXPECT_NEAR(
      drift.rotation_deg_per_100m, expected_deg_per_100m, 1e-3 * expected_deg_per_100m);
  EXPECT_GT(drift.translation_percent, 1.0); // the curved path also ends elsewhere
}

TEST(OdometryMetrics, PerfectEstimateHasZeroErrors)
{
  const PoseVector reference = curvyDrive(400, 3);
  const auto drift = pcl_wgicp::computeKittiDrift(reference, reference);
  EXPECT_GT(drift.num_segments, 0u);
  EXPECT_LT(drift.translation_percent, 1e-4);
  const auto rpe = pcl_wgicp::computeRelativePoseErrors(reference, reference);
  ASSERT_EQ(rpe.translation_m.size(), 399u);
  EXPECT_LT(pcl_wgicp::summarizeErrors(rpe.translation_m).max, 1e-9);
  EXPECT_LT(pcl_wgicp::summarizeErrors(rpe.rotation_deg).max, 1e-6);
  EXPECT_LT(pcl_wgicp::computeAbsoluteTrajectoryError(reference, reference), 1e-9);
}

TEST(OdometryMetrics, AgreesWithDevkitOnSyntheticDrive)
{
  const PoseVector reference = curvyDrive(1300, 11);
  const PoseVector estimate = noisyEstimate(reference, 12);
  const std::vector<devkit::errors> expected
      = devkit::calcSequenceErrors(reference, estimate);
  const auto segments = pcl_wgicp::computeSegmentErrors(
      reference, estimate, pcl_wgicp::kittiSegmentLengths());
  ASSERT_GT(expected.size(), 200u);
  ASSERT_EQ(segments.size(), expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k) {
    EXPECT_EQ(segments[k].first_frame,
              static_cast<std::size_t>(expected[k].first_frame));
    EXPECT_EQ(segments[k].length, expected[k].len);
    EXPECT_FLOAT_EQ(segments[k].translation_error, expected[k].t_err)
        << "segment " << k;
    EXPECT_FLOAT_EQ(segments[k].rotation_error, expected[k].r_err) << "segment " << k;
    EXPECT_FLOAT_EQ(segments[k].speed, expected[k].speed);
  }
  float t_err = 0, r_err = 0;
  devkit::stats(expected, t_err, r_err);
  const auto drift = pcl_wgicp::computeKittiDrift(reference, estimate);
  EXPECT_GT(drift.translation_percent, 0.1); // the noise really drifts
  EXPECT_NEAR(
      drift.translation_percent, 100.0 * t_err, 1e-5 * drift.translation_percent);
  EXPECT_NEAR(drift.rotation_deg_per_100m,
              100.0 * 180.0 / M_PI * r_err,
              1e-5 * drift.rotation_deg_per_100m);
}

TEST(OdometryMetrics, ShortSequenceNeedsShortSegments)
{
  // 77 frames 0.7 m apart, like the raw drive in the data folder: ~53 m, no 100 m
  // segment.
  const PoseVector reference = straightLine(77, 0.7);
  PoseVector estimate = reference;
  for (Eigen::Matrix4d& T : estimate)
    T(0, 3) *= 0.99;
  const auto kitti = pcl_wgicp::computeKittiDrift(reference, estimate);
  EXPECT_EQ(kitti.num_segments, 0u);
  EXPECT_TRUE(std::isnan(kitti.translation_percent));
  const auto segments = pcl_wgicp::computeSegmentErrors(
      reference, estimate, pcl_wgicp::shortSegmentLengths(), 10);
  ASSERT_FALSE(segments.empty());
  for (const auto& s : segments) {
    EXPECT_LE(s.last_frame, 76u);
    // the segment spans more than L and at most L + one frame step
    const double span = 0.7 * static_cast<double>(s.last_frame - s.first_frame);
    // (distances accumulate in float, as in the devkit, so a span may equal L to ~1e-5)
    EXPECT_GT(span, s.length - 1e-4);
    EXPECT_LE(span, s.length + 0.7 + 1e-4);
    EXPECT_NEAR(s.translation_error, 0.01 * span / s.length, 1e-5);
  }
  const auto drift = pcl_wgicp::computeSegmentDrift(
      reference, estimate, pcl_wgicp::shortSegmentLengths(), 10);
  EXPECT_EQ(drift.num_segments, segments.size());
  EXPECT_GT(drift.translation_percent, 1.0);
  EXPECT_LT(drift.translation_percent, 1.0 * (1.0 + 0.7 / 5.0) + 1e-4);
}

TEST(OdometryMetrics, RelativePoseErrorOfOnePerturbedFrame)
{
  const PoseVector reference = curvyDrive(20, 5);
  PoseVector estimate = reference;
  const Eigen::Vector3d offset(0.06, -0.08, 0.0); // 0.1 m in frame 7's own coordinates
  estimate[7] = estimate[7] * pose(Eigen::Matrix3d::Identity(), offset);
  estimate[12] = estimate[12] * pose(rotZ(M_PI / 180.0), Eigen::Vector3d::Zero()); // 1°
  const auto rpe = pcl_wgicp::computeRelativePoseErrors(reference, estimate);
  ASSERT_EQ(rpe.translation_m.size(), 19u);
  // Frame 13 undoes the 1° turn, which also swings the next step t_13 by 1°: the error
  // is exactly |Rz(−1°) t_13 − t_13|.
  const Eigen::Vector3d t13
      = (reference[12].inverse() * reference[13]).topRightCorner<3, 1>();
  const double swing = (rotZ(-M_PI / 180.0) * t13 - t13).norm();
  EXPECT_GT(swing, 0.01);
  for (std::size_t k = 0; k < 19; ++k) {
    const std::size_t frame = k + 1;
    const bool moved = frame == 7 || frame == 8;
    const bool turned = frame == 12 || frame == 13;
    const double expected_t = moved ? 0.1 : (frame == 13 ? swing : 0.0);
    EXPECT_NEAR(rpe.translation_m[k], expected_t, 1e-9) << "frame " << frame;
    EXPECT_NEAR(rpe.rotation_deg[k], turned ? 1.0 : 0.0, 1e-9) << "frame " << frame;
  }
  const auto summary = pcl_wgicp::summarizeErrors(rpe.translation_m);
  EXPECT_NEAR(summary.max, 0.1, 1e-9);
}

TEST(OdometryMetrics, AbsoluteTrajectoryErrorWithAndWithoutAlignment)
{
  const PoseVector reference = curvyDrive(200, 8);
  // A rigidly moved copy: unaligned error is large, aligned error vanishes.
  const Eigen::Matrix4d G = pose(rotZ(0.05), Eigen::Vector3d(1.0, 2.0, 0.5));
  PoseVector moved;
  for (const auto& T : reference)
    moved.push_back(G * T);
  EXPECT_GT(pcl_wgicp::computeAbsoluteTrajectoryError(
                reference, moved, pcl_wgicp::AteAlignment::NONE),
            1.0);
  EXPECT_LT(pcl_wgicp::computeAbsoluteTrajectoryError(
                reference, moved, pcl_wgicp::AteAlignment::RIGID),
            1e-9);
  // A constant shift of 0.3 m: exactly 0.3 unaligned.
  PoseVector shifted = reference;
  for (auto& T : shifted)
    T.topRightCorner<3, 1>() += Eigen::Vector3d(0.0, 0.3, 0.0);
  EXPECT_NEAR(pcl_wgicp::computeAbsoluteTrajectoryError(
                  reference, shifted, pcl_wgicp::AteAlignment::NONE),
              0.3,
              1e-12);
  // Alternating ±0.1 m noise along z cannot be aligned away: ATE stays 0.1.
  PoseVector noisy = reference;
  for (std::size_t i = 0; i < noisy.size(); ++i)
    noisy[i](2, 3) += (i % 2 ? 0.1 : -0.1);
  EXPECT_NEAR(pcl_wgicp::computeAbsoluteTrajectoryError(reference, noisy), 0.1, 2e-3);
}

TEST(OdometryMetrics, SummaryAndBadInput)
{
  const auto s = pcl_wgicp::summarizeErrors({ 4.0, 1.0, 3.0, 2.0 });
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.max, 4.0);
  EXPECT_DOUBLE_EQ(pcl_wgicp::summarizeErrors({ 3.0, 1.0, 2.0 }).median, 2.0);
  EXPECT_TRUE(std::isnan(pcl_wgicp::summarizeErrors({}).mean));
  const PoseVector a = straightLine(10), b = straightLine(9);
  EXPECT_THROW(pcl_wgicp::computeKittiDrift(a, b), std::invalid_argument);
  EXPECT_THROW(pcl_wgicp::computeRelativePoseErrors(a, b), std::invalid_argument);
  EXPECT_THROW(pcl_wgicp::computeAbsoluteTrajectoryError(a, b), std::invalid_argument);
  EXPECT_THROW(pcl_wgicp::computeSegmentErrors(a, a, { 1.0 }, 0),
               std::invalid_argument);
}

TEST(OdometryMetrics, PairedDifferenceWithItsBootstrapInterval)
{
  // A constant difference has a zero-width interval at it.
  const std::vector<double> base{ 1.0, 2.0, 3.0, 4.0 };
  std::vector<double> shifted = base;
  for (double& v : shifted)
    v += 0.5;
  const pcl_wgicp::PairedDifference c = pcl_wgicp::pairedDifference(shifted, base);
  EXPECT_DOUBLE_EQ(c.mean, 0.5);
  EXPECT_DOUBLE_EQ(c.median, 0.5);
  EXPECT_NEAR(c.low, 0.5, 1e-12);
  EXPECT_NEAR(c.high, 0.5, 1e-12);
  EXPECT_TRUE(c.excludesZero());

  // Normal differences: the interval is close to mean +- 1.96 sd / sqrt(n).
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.2, 1.0);
  std::vector<double> a(400), b(400, 0.0);
  for (double& v : a)
    v = noise(rng);
  const pcl_wgicp::PairedDifference d = pcl_wgicp::pairedDifference(a, b);
  double sd = 0.0;
  for (const double v : a)
    sd += (v - d.mean) * (v - d.mean);
  sd = std::sqrt(sd / (a.size() - 1));
  const double half = 1.96 * sd / std::sqrt(static_cast<double>(a.size()));
  EXPECT_NEAR(d.low, d.mean - half, 0.15 * half);
  EXPECT_NEAR(d.high, d.mean + half, 0.15 * half);
  EXPECT_EQ(d.count, 400u);
  // Deterministic from its seed; another seed moves the bounds only a little.
  const pcl_wgicp::PairedDifference again = pcl_wgicp::pairedDifference(a, b);
  EXPECT_EQ(again.low, d.low);
  EXPECT_EQ(again.high, d.high);
  const pcl_wgicp::PairedDifference other = pcl_wgicp::pairedDifference(a, b, 10000, 7);
  EXPECT_NEAR(other.low, d.low, 0.1 * half);

  // Non-finite pairs are left out; nothing finite gives NaN; bad input throws.
  std::vector<double> with_nan = shifted;
  with_nan[1] = std::nan("");
  EXPECT_EQ(pcl_wgicp::pairedDifference(with_nan, base).count, 3u);
  EXPECT_TRUE(std::isnan(pcl_wgicp::pairedDifference({}, {}).mean));
  EXPECT_THROW(pcl_wgicp::pairedDifference({ 1.0 }, { 1.0, 2.0 }),
               std::invalid_argument);
  EXPECT_THROW(pcl_wgicp::pairedDifference(base, base, 0), std::invalid_argument);
}

} // namespace test_odometry_metrics
