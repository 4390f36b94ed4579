// Deskewing (core/deskew.h): the time of a point from its azimuth in KITTI's sweep, the
// screw motion during a sweep, and a synthetic distorted sweep put back in place.
#include <pcl_wgicp/core/deskew.h>
#include <pcl_wgicp/core/se3.h>

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_deskew
{

using pcl_wgicp::core::SweepModel;
using pcl_wgicp::core::SweepMotion;
using pcl_wgicp::core::sweepTime;

namespace
{

Eigen::Matrix4d
motion(double yaw_deg, double forward, double left)
{
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>()
      = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ())
            .toRotationMatrix();
  T(0, 3) = forward;
  T(1, 3) = left;
  return T;
}

} // namespace

TEST(Deskew, SweepTimeFollowsKittisSweep)
{
  const SweepModel kitti; // 0.1 s, clockwise from the back, reference at the front
  EXPECT_NEAR(sweepTime(10.0, 0.0, kitti), 0.0, 1e-12);    // front: reference time
  EXPECT_NEAR(sweepTime(0.0, 10.0, kitti), -0.025, 1e-12); // left: a quarter before
  EXPECT_NEAR(sweepTime(0.0, -10.0, kitti), 0.025, 1e-12); // right: a quarter after
  EXPECT_NEAR(sweepTime(-10.0, 0.01, kitti), -0.05, 1e-4); // back-left: the start
  EXPECT_NEAR(sweepTime(-10.0, -0.01, kitti), 0.05, 1e-4); // back-right: the end
  EXPECT_EQ(sweepTime(0.0, 0.0, kitti), 0.0);
  // Monotonic over the sweep: clockwise from the back, time increases.
  double previous = -1.0;
  for (int k = 1; k < 360; ++k) {
    const double azimuth = M_PI - k * M_PI / 180.0; // 179, 178, ... -179 degrees
    const double t = sweepTime(std::cos(azimuth), std::sin(azimuth), kitti);
    EXPECT_GT(t, previous);
    EXPECT_GE(t, -0.05);
    EXPECT_LT(t, 0.05);
    previous = t;
  }
  // Counter-clockwise with the reference at the back: the right is a quarter after,
  // the left a quarter before.
  SweepModel other;
  other.clockwise = false;
  other.reference_azimuth = M_PI;
  other.period = 0.2;
  EXPECT_NEAR(sweepTime(0.0, -10.0, other), 0.05, 1e-12);
  EXPECT_NEAR(sweepTime(0.0, 10.0, other), -0.05, 1e-12);
  EXPECT_NEAR(sweepTime(-10.0, 0.0, other), 0.0, 1e-12);
}

TEST(Deskew, MotionIsTheScrewOfTheFrameInterval)
{
  const Eigen::Matrix4d relative = motion(6.0, 1.5, 0.2);
  const SweepMotion m(relative, 0.1);
  // At tau = frame_period the sensor has moved by the whole relative motion; half-way,
  // by half the screw (twice the half makes the whole); at 0 not at all.
  EXPECT_LT((m.at(0.1) - relative).norm(), 1e-12);
  EXPECT_LT((m.at(0.05) * m.at(0.05) - relative).norm(), 1e-12);
  EXPECT_LT((m.at(0.0) - Eigen::Matrix4d::Identity()).norm(), 1e-15);
  EXPECT_LT((m.at(-0.03) * m.at(0.03) - Eigen::Matrix4d::Identity()).norm(), 1e-12);
  EXPECT_THROW(SweepMotion(relative, 0.0), std::invalid_argument);
  Eigen::Matrix4d bad = relative;
  bad(0, 3) = std::nan("");
  EXPECT_THROW(SweepMotion(bad, 0.1), std::invalid_argument);
  EXPECT_THROW(SweepMotion(relative, 0.1, SweepModel(), 0), std::invalid_argument);
}

TEST(Deskew, PutsADistortedSweepBackInPlace)
{
  // A static world seen by a sensor that moves 1.5 m and turns 4 degrees per 0.1 s
  // frame interval while it sweeps clockwise from the back (KITTI). At time tau the
  // beam points at azimuth -2 pi tau / period in the sensor frame of that moment; what
  // it hits there is a point of the world (the reference frame) at m.at(tau) · p.
  const Eigen::Matrix4d relative = motion(4.0, 1.5, 0.1);
  const SweepModel kitti;
  const SweepMotion m(relative, 0.1, kitti);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> range(3.0, 60.0), time(-0.0499, 0.0499),
      height(-1.7, 3.0);
  double raw_max = 0.0, deskewed_max = 0.0;
  for (int k = 0; k < 5000; ++k) {
    const double tau = time(rng), r = range(rng);
    const double a = -2.0 * M_PI * tau / kitti.period;
    const Eigen::Vector3d seen(r * std::cos(a), r * std::sin(a), height(rng));
    ASSERT_NEAR(sweepTime(seen.x(), seen.y(), kitti), tau, 1e-12);
    const Eigen::Vector3d world = (m.at(tau) * seen.homogeneous()).head<3>();
    float x = static_cast<float>(seen.x()), y = static_cast<float>(seen.y()),
          z = static_cast<float>(seen.z());
    raw_max = std::max(raw_max, (seen - world).norm());
    m.apply(x, y, z);
    deskewed_max = std::max(deskewed_max, (Eigen::Vector3d(x, y, z) - world).norm());
  }
  EXPECT_GT(raw_max, 0.5);       // the distortion is large (up to ~0.75 m + turning)
  EXPECT_LT(deskewed_max, 3e-3); // and gone, up to the table's 0.1 ms steps
  // Non-finite points stay as they are.
  float x = std::nanf(""), y = 1.0f, z = 2.0f;
  m.apply(x, y, z);
  EXPECT_TRUE(std::isnan(x));
  EXPECT_EQ(y, 1.0f);
}

TEST(Deskew, TimesFromATimeFieldInAnyUnit)
{
  using pcl_wgicp::core::sweepTimesFromStamps;
  // One 0.1 s sweep in seconds (absolute, as Hesai writes), ms, us and ns (Ouster).
  for (const double unit : { 1.0, 1e3, 1e6, 1e9 }) {
    const double start = unit == 1.0 ? 1.7e9 : 0.0;
    const std::vector<float> tau
        = sweepTimesFromStamps({ start, start + 0.025 * unit, start + 0.1 * unit });
    ASSERT_EQ(tau.size(), 3u) << unit;
    EXPECT_NEAR(tau[0], -0.05, 1e-6) << unit; // relative to the sweep's middle
    EXPECT_NEAR(tau[1], -0.025, 1e-6) << unit;
    EXPECT_NEAR(tau[2], 0.05, 1e-6) << unit;
  }
  const std::vector<float> with_nan = sweepTimesFromStamps({ 0.0, std::nan(""), 0.1 });
  EXPECT_TRUE(std::isnan(with_nan[1]));
  EXPECT_TRUE(sweepTimesFromStamps({ 5.0, 5.0 }).empty()); // no timing in it
  EXPECT_TRUE(sweepTimesFromStamps({}).empty());
  EXPECT_THROW(sweepTimesFromStamps({ 0.0, 3.0 }), std::invalid_argument); // 3 s
}

TEST(Deskew, ATimeFieldDeskewsAsTheAzimuthDoes)
{
  // A point's own time gives the azimuth's correction; a time outside the tabulated
  // sweep is still exact; a NaN time falls back on the azimuth.
  const SweepMotion sweep(motion(2.0, 1.0, 0.1), 0.1);
  const SweepModel kitti;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-30.0f, 30.0f);
  for (int k = 0; k < 200; ++k) {
    float x = u(rng), y = u(rng), z = 0.1f * u(rng);
    float ax = x, ay = y, az = z, tx = x, ty = y, tz = z, nx = x, ny = y, nz = z;
    sweep.apply(ax, ay, az);
    sweep.applyAt(sweepTime(x, y, kitti), tx, ty, tz);
    sweep.applyAt(std::nan(""), nx, ny, nz);
    EXPECT_NEAR(tx, ax, 2e-3f);
    EXPECT_NEAR(ty, ay, 2e-3f);
    EXPECT_EQ(nx, ax);
    EXPECT_EQ(nz, az);
  }
  float x = 10.0f, y = 0.0f, z = 0.0f;
  sweep.applyAt(0.08, x, y, z); // past the sweep's end: the exact screw at 0.08 s
  const Eigen::Vector4d expected
      = sweep.at(0.08) * Eigen::Vector4d(10.0, 0.0, 0.0, 1.0);
  EXPECT_NEAR(x, expected.x(), 1e-4);
  EXPECT_NEAR(y, expected.y(), 1e-4);
}

} // namespace test_deskew
