// Degenerate and awkward geometry: a single plane, a long corridor, six points, two
// identical clouds, and a scene 10 km from the origin. For each: the pose is finite,
// hasConverged() tells the truth, and the final Hessian (getFinalHessian(), ordering rx
// ry rz tx ty tz) flags the directions the geometry does not constrain.
#include "registration_test_utils.h"
#include "synthetic_scene.h"

#include <pcl_wgicp/wgicp.h>

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <random>

// This file's own namespace: the unity build compiles several test files together.
namespace test_degenerate_scenes
{

namespace
{

using pcl_wgicp_test::makePose;
using pcl_wgicp_test::rotationErrorDeg;
using pcl_wgicp_test::translationError;
using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

/** The eigen-decomposition of a 3x3 block of the Hessian (rotation or translation). */
struct BlockSpectrum {
  Eigen::Vector3d values;  ///< ascending
  Eigen::Matrix3d vectors; ///< columns, matching values
  double ratio() const
  {
    return values(0) / values(2);
  }
};

BlockSpectrum
spectrum(const Matrix6d& H, int first)
{
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(H.block<3, 3>(first, first));
  return { eig.eigenvalues(), eig.eigenvectors() };
}

/** smallest / largest eigenvalue of the whole 6x6 Hessian. */
double
fullRatio(const Matrix6d& H)
{
  Eigen::SelfAdjointEigenSolver<Matrix6d> eig(H);
  return eig.eigenvalues()(0) / eig.eigenvalues()(5);
}

Cloud::Ptr
transformed(const std::vector<Eigen::Vector3d>& points,
            const Eigen::Matrix4d& T,
            const Eigen::Vector3d& offset = Eigen::Vector3d::Zero())
{
  Cloud::Ptr cloud(new Cloud);
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d q = (T * p.homogeneous()).head<3>() + offset;
    cloud->push_back(pcl::PointXYZ(static_cast<float>(q.x()),
                                   static_cast<float>(q.y()),
                                   static_cast<float>(q.z())));
  }
  return cloud;
}

struct Outcome {
  Eigen::Matrix4d pose;
  bool converged;
  Matrix6d hessian;
};

/** Align source = T_true⁻¹ · scene to target = scene; the estimate should be T_true. */
template <typename Scalar = float>
Outcome
align(const Cloud::Ptr& source, const Cloud::Ptr& target, int k = 20)
{
  pcl_wgicp::
      WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ, Scalar>
          reg;
  reg.setInputSource(source);
  reg.setInputTarget(target);
  reg.setCorrespondenceRandomness(k);
  reg.setMaxCorrespondenceDistance(2.0);
  reg.setMaximumIterations(100);
  Cloud out;
  reg.align(out);
  return { reg.getFinalTransformation().template cast<double>(),
           reg.hasConverged(),
           reg.getFinalHessian() };
}

std::vector<Eigen::Vector3d>
planePoints(int n, unsigned seed)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-10.0, 10.0);
  std::normal_distribution<double> noise(0.0, 0.005);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < n; ++i)
    points.emplace_back(u(rng), u(rng), noise(rng));
  return points;
}

/** A 200 m corridor along x: floor, ceiling and two walls (4 m wide, 3 m high). */
std::vector<Eigen::Vector3d>
corridorPoints(int n, unsigned seed)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> along(-100.0, 100.0), u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.005);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < n; ++i) {
    const double x = along(rng), a = u(rng);
    switch (i % 4) {
    case 0:
      points.emplace_back(x, -2 + 4 * a, noise(rng));
      break;
    case 1:
      points.emplace_back(x, -2 + 4 * a, 3 + noise(rng));
      break;
    case 2:
      points.emplace_back(x, -2 + noise(rng), 3 * a);
      break;
    default:
      points.emplace_back(x, 2 + noise(rng), 3 * a);
      break;
    }
  }
  return points;
}

std::vector<Eigen::Vector3d>
streetPoints()
{
  const auto scan = pcl_wgicp_test::makeStreetScan(
      7, Eigen::Matrix4d::Identity(), Eigen::Vector3d::Zero(), 0.005, 800);
  std::vector<Eigen::Vector3d> points;
  for (const auto& p : *scan.cloud)
    points.push_back(p.getVector3fMap().cast<double>());
  return points;
}

// The reference: a well-conditioned street scene. Every block ratio is far from zero.
TEST(DegenerateScenes, StreetIsWellConditioned)
{
  const auto scene = streetPoints();
  const Eigen::Matrix4d truth
      = makePose(2.0, 0.5, -0.5, Eigen::Vector3d(0.3, -0.2, 0.05));
  const Outcome r = align(transformed(scene, truth.inverse()),
                          transformed(scene, Eigen::Matrix4d::Identity()));
  ASSERT_TRUE(r.pose.allFinite());
  EXPECT_TRUE(r.converged);
  EXPECT_LT(translationError(r.pose, truth), 0.01);
  EXPECT_LT(rotationErrorDeg(r.pose, truth), 0.05);
  EXPECT_GT(spectrum(r.hessian, 0).ratio(), 0.02);
  EXPECT_GT(spectrum(r.hessian, 3).ratio(), 0.1); // a corridor's is below 0.05
  EXPECT_GT(fullRatio(r.hessian), 1e-4);
}

// A single plane z = 0 constrains z, rx, ry only: tx, ty, rz are free.
TEST(DegenerateScenes, SinglePlaneFlagsInPlaneMotion)
{
  const auto scene = planePoints(4000, 1);
  const Eigen::Matrix4d truth
      = makePose(0.0, 1.0, -1.0, Eigen::Vector3d(0.0, 0.0, 0.1));
  const Outcome r = align(transformed(scene, truth.inverse()),
                          transformed(scene, Eigen::Matrix4d::Identity()));
  ASSERT_TRUE(r.pose.allFinite());
  EXPECT_TRUE(r.converged);
  // The constrained part is right: the estimated plane is the target plane.
  const Eigen::Matrix4d dT = r.pose * truth.inverse();
  EXPECT_NEAR(dT(2, 3), 0.0, 0.005);
  EXPECT_LT(std::acos(std::min(1.0, dT(2, 2))) * 180 / M_PI, 0.05);
  // Translation block: one large eigenvalue along z, two tiny ones (x, y).
  const BlockSpectrum t = spectrum(r.hessian, 3);
  EXPECT_LT(t.values(1) / t.values(2), 0.01);
  EXPECT_GT(std::abs(t.vectors(2, 2)), 0.999);
  // Rotation block: rz (about the normal) is the free direction.
  const BlockSpectrum w = spectrum(r.hessian, 0);
  EXPECT_LT(w.ratio(), 0.01);
  EXPECT_GT(std::abs(w.vectors(2, 0)), 0.999);
  EXPECT_LT(fullRatio(r.hessian), 1e-4);
}

// A long corridor: floor, ceiling and walls constrain everything but the motion along
// it.
TEST(DegenerateScenes, CorridorFlagsMotionAlongItsAxis)
{
  const auto scene = corridorPoints(8000, 2);
  const Eigen::Matrix4d truth
      = makePose(1.0, 0.0, 0.5, Eigen::Vector3d(0.0, 0.1, -0.05));
  const Outcome r = align(transformed(scene, truth.inverse()),
                          transformed(scene, Eigen::Matrix4d::Identity()));
  ASSERT_TRUE(r.pose.allFinite());
  EXPECT_TRUE(r.converged);
  const Eigen::Matrix4d dT = r.pose * truth.inverse();
  EXPECT_NEAR(dT(1, 3), 0.0, 0.005);
  EXPECT_NEAR(dT(2, 3), 0.0, 0.005);
  EXPECT_LT(rotationErrorDeg(r.pose, truth), 0.05);
  // Translation block: the free direction is x (ratio 0.012 measured, a street's is >
  // 0.1), the other two are well constrained.
  const BlockSpectrum t = spectrum(r.hessian, 3);
  EXPECT_LT(t.ratio(), 0.05);
  EXPECT_GT(std::abs(t.vectors(0, 0)), 0.999);
  EXPECT_GT(t.values(1) / t.values(2), 0.1);
  // Roll has a 2 m lever arm against 100 m for yaw and pitch: weak (ratio ~8e-4) but
  // finite.
  EXPECT_TRUE(r.hessian.allFinite());
  EXPECT_GT(spectrum(r.hessian, 0).values(0), 0.0);
  EXPECT_LT(fullRatio(r.hessian), 1e-4);
}

// Six points: with the default k = 20 the alignment must refuse, cleanly.
TEST(DegenerateScenes, SixPointsWithDefaultKFailsCleanly)
{
  const std::vector<Eigen::Vector3d> scene = { { 0, 0, 0 }, { 5, 0, 0 }, { 0, 5, 0 },
                                               { 0, 0, 5 }, { 5, 5, 1 }, { 2, -3, 4 } };
  const Eigen::Matrix4d truth
      = makePose(1.0, 0.0, 0.0, Eigen::Vector3d(0.05, 0.0, 0.0));
  const Outcome r = align(transformed(scene, truth.inverse()),
                          transformed(scene, Eigen::Matrix4d::Identity()));
  ASSERT_TRUE(r.pose.allFinite());
  EXPECT_FALSE(r.converged);
  EXPECT_TRUE(r.pose.isApprox(Eigen::Matrix4d::Identity()));
}

// Six points with k = 5: if the solver says it converged, the answer must be right.
TEST(DegenerateScenes, SixPointsWithSmallKIsTruthful)
{
  const std::vector<Eigen::Vector3d> scene = { { 0, 0, 0 }, { 5, 0, 0 }, { 0, 5, 0 },
                                               { 0, 0, 5 }, { 5, 5, 1 }, { 2, -3, 4 } };
  const Eigen::Matrix4d truth
      = makePose(1.0, 0.0, 0.0, Eigen::Vector3d(0.05, 0.0, 0.0));
  const Outcome r = align(transformed(scene, truth.inverse()),
                          transformed(scene, Eigen::Matrix4d::Identity()),
                          5);
  ASSERT_TRUE(r.pose.allFinite());
  ASSERT_TRUE(r.hessian.allFinite());
  if (r.converged) {
    EXPECT_LT(translationError(r.pose, truth), 0.01);
    EXPECT_LT(rotationErrorDeg(r.pose, truth), 0.1);
  }
}

// Two identical clouds: the identity, exactly, and converged.
TEST(DegenerateScenes, IdenticalCloudsGiveIdentity)
{
  const auto scene = streetPoints();
  const Cloud::Ptr cloud = transformed(scene, Eigen::Matrix4d::Identity());
  const Cloud::Ptr copy(new Cloud(*cloud));
  const Outcome r = align(cloud, copy);
  ASSERT_TRUE(r.pose.allFinite());
  EXPECT_TRUE(r.converged);
  EXPECT_LT(translationError(r.pose, Eigen::Matrix4d::Identity()), 1e-6);
  EXPECT_LT(rotationErrorDeg(r.pose, Eigen::Matrix4d::Identity()), 1e-4);
}

/** The street scene aligned at the origin and 10 km away must agree within 1 mm / 0.001
 * deg, comparing both estimates in the scene's own frame. */
template <typename Scalar>
void
expectSameAccuracyFarFromOrigin()
{
  const auto scene = streetPoints();
  const Eigen::Matrix4d truth
      = makePose(2.0, 0.5, -0.5, Eigen::Vector3d(0.3, -0.2, 0.05));
  const Eigen::Vector3d offset(7071.0, 7071.0, 30.0); // 10 km in the plane
  const Outcome near = align<Scalar>(transformed(scene, truth.inverse()),
                                     transformed(scene, Eigen::Matrix4d::Identity()));
  const Outcome far
      = align<Scalar>(transformed(scene, truth.inverse(), offset),
                      transformed(scene, Eigen::Matrix4d::Identity(), offset));
  ASSERT_TRUE(far.pose.allFinite());
  EXPECT_TRUE(near.converged);
  EXPECT_TRUE(far.converged);
  Eigen::Matrix4d shift = Eigen::Matrix4d::Identity();
  shift.topRightCorner<3, 1>() = offset;
  const Eigen::Matrix4d far_in_scene = shift.inverse() * far.pose * shift;
  EXPECT_LT(translationError(far_in_scene, near.pose), 0.001);
  EXPECT_LT(rotationErrorDeg(far_in_scene, near.pose), 0.001);
  EXPECT_LT(translationError(far_in_scene, truth), 0.01);
}

TEST(DegenerateScenes, FarFromOriginDoubleTransform)
{
  expectSameAccuracyFarFromOrigin<double>();
}

// The default Scalar = float: the solver works in double whatever Scalar is.
TEST(DegenerateScenes, FarFromOriginFloatTransform)
{
  expectSameAccuracyFarFromOrigin<float>();
}

} // namespace

} // namespace test_degenerate_scenes
