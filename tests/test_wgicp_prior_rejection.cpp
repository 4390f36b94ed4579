// Two options of the registration: the motion prior around the guess
// (setMotionPrior) and adaptive rejection by a weight threshold
// (setRejectionThreshold).
#include "registration_test_utils.h"
#include "synthetic_scene.h"

#include <pcl_wgicp/wgicp.h>

#include <gtest/gtest.h>

#include <random>

// This file's own namespace: the unity build compiles several test files together.
namespace test_wgicp_prior_rejection
{

namespace
{

using pcl_wgicp_test::makePose;
using pcl_wgicp_test::rotationErrorDeg;
using pcl_wgicp_test::translationError;
using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using Registration
    = pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>;

struct Scene {
  Cloud::Ptr source, target;
  Eigen::Matrix4d truth; ///< target <- source
};

/** The synthetic street (well conditioned in all six directions) seen from two poses.
 */
Scene
street()
{
  Scene s;
  s.truth = makePose(3.0, 0.5, -0.4, Eigen::Vector3d(0.8, -0.3, 0.05));
  s.target = pcl_wgicp_test::makeStreetScan(
                 1, Eigen::Matrix4d::Identity(), Eigen::Vector3d::Zero())
                 .cloud;
  s.source
      = pcl_wgicp_test::makeStreetScan(2, s.truth.inverse(), Eigen::Vector3d::Zero())
            .cloud;
  return s;
}

/** A 60 m corridor along x (floor, ceiling, two walls): nothing fixes x. */
Scene
corridor()
{
  auto sample = [](unsigned seed, const Eigen::Matrix4d& sensor_from_world) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> along(-30.0, 30.0), u(0.0, 1.0);
    std::normal_distribution<double> noise(0.0, 0.005);
    Cloud::Ptr cloud(new Cloud);
    for (int i = 0; i < 8000; ++i) {
      const double x = along(rng), a = u(rng);
      Eigen::Vector3d p;
      switch (i % 4) {
      case 0:
        p = { x, -2 + 4 * a, noise(rng) };
        break;
      case 1:
        p = { x, -2 + 4 * a, 3 + noise(rng) };
        break;
      case 2:
        p = { x, -2 + noise(rng), 3 * a };
        break;
      default:
        p = { x, 2 + noise(rng), 3 * a };
        break;
      }
      const Eigen::Vector3d q = (sensor_from_world * p.homogeneous()).head<3>();
      cloud->push_back(pcl::PointXYZ(static_cast<float>(q.x()),
                                     static_cast<float>(q.y()),
                                     static_cast<float>(q.z())));
    }
    return cloud;
  };
  Scene s;
  s.truth = makePose(1.0, 0.0, 0.0, Eigen::Vector3d(0.5, 0.1, 0.02));
  s.target = sample(1, Eigen::Matrix4d::Identity());
  s.source = sample(2, s.truth.inverse());
  return s;
}

struct Result {
  Eigen::Matrix4d pose;
  bool converged;
};

Result
run(const Scene& s, const Eigen::Matrix4d& guess, double alpha)
{
  Registration reg;
  reg.setInputSource(s.source);
  reg.setInputTarget(s.target);
  reg.setMaxCorrespondenceDistance(1.0);
  reg.setMotionPrior(alpha);
  Cloud out;
  reg.align(out, guess.cast<float>());
  return { reg.getFinalTransformation().cast<double>(), reg.hasConverged() };
}

TEST(MotionPrior, OffByDefaultAndTheDataWinWhereTheyConstrain)
{
  EXPECT_EQ(Registration().getMotionPrior(), 0.0);
  const Scene s = street();
  // A constant-velocity guess 15 cm and 0.8 degrees off.
  const Eigen::Matrix4d guess
      = makePose(0.8, 0.0, 0.0, Eigen::Vector3d(0.1, 0.1, 0.03)) * s.truth;
  const Result plain = run(s, guess, 0.0);
  const Result prior = run(s, guess, 0.01);
  ASSERT_TRUE(plain.converged);
  ASSERT_TRUE(prior.converged);
  EXPECT_LT(translationError(plain.pose, s.truth), 0.005);
  // A weak prior on a well-conditioned scene moves the estimate by well under the
  // guess's error (the guess is 15 cm off).
  EXPECT_LT(translationError(prior.pose, s.truth), 0.01);
  EXPECT_LT(rotationErrorDeg(prior.pose, s.truth), 0.05);
}

TEST(MotionPrior, AStrongPriorHoldsTheGuess)
{
  const Scene s = street();
  const Eigen::Matrix4d guess
      = makePose(0.8, 0.0, 0.0, Eigen::Vector3d(0.1, 0.1, 0.03)) * s.truth;
  const Result held = run(s, guess, 1e5);
  ASSERT_TRUE(held.converged);
  EXPECT_LT(translationError(held.pose, guess), 0.002);
  EXPECT_LT(rotationErrorDeg(held.pose, guess), 0.01);
  // ... and a moderate one lands between the guess and the data's optimum.
  const Result data = run(s, guess, 0.0);
  const Result mid = run(s, guess, 1.0);
  ASSERT_TRUE(mid.converged);
  EXPECT_LT(translationError(mid.pose, guess), translationError(data.pose, guess));
  EXPECT_LT(translationError(mid.pose, data.pose), translationError(guess, data.pose));
}

TEST(MotionPrior, ACorridorKeepsTheGuessAlongItsAxisAndTheDataAcross)
{
  const Scene s = corridor();
  // The guess is 30 cm off along the axis (unobservable) and 8 cm across (observable).
  Eigen::Matrix4d guess = s.truth;
  guess(0, 3) += 0.3;
  guess(1, 3) += 0.08;
  const Result prior = run(s, guess, 0.01);
  ASSERT_TRUE(prior.converged);
  const Eigen::Vector3d t = prior.pose.topRightCorner<3, 1>();
  EXPECT_NEAR(t.x(), guess(0, 3), 0.01);    // along: the guess
  EXPECT_NEAR(t.y(), s.truth(1, 3), 0.005); // across: the data
  EXPECT_NEAR(t.z(), s.truth(2, 3), 0.005);
  EXPECT_LT(rotationErrorDeg(prior.pose, s.truth), 0.05);
}

TEST(MotionPrior, GradientsAreRefusedAndBadWeightsFail)
{
  const Scene s = street();
  Registration reg;
  reg.setInputSource(s.source);
  reg.setInputTarget(s.target);
  reg.setMaxCorrespondenceDistance(1.0);
  reg.setTransformationEpsilon(1e-9);
  reg.setRotationEpsilon(1e-9);
  reg.setMotionPrior(0.01);
  Cloud out;
  reg.align(out, s.truth.cast<float>());
  ASSERT_TRUE(reg.hasConverged());
  EXPECT_FALSE(reg.computeGradients());
  reg.setMotionPrior(0.0);
  reg.align(out, s.truth.cast<float>());
  ASSERT_TRUE(reg.hasConverged());
  EXPECT_TRUE(reg.computeGradients());

  for (const double bad : { -1.0,
                            std::numeric_limits<double>::quiet_NaN(),
                            std::numeric_limits<double>::infinity() }) {
    reg.setMotionPrior(bad);
    reg.align(out, s.truth.cast<float>());
    EXPECT_FALSE(reg.hasConverged()) << bad;
    EXPECT_TRUE(reg.getFinalTransformation().allFinite()) << bad;
  }
}

/** Weights: the first `low` fraction of the points weigh 0.1, the rest 0.9. */
std::vector<float>
twoLevelWeights(std::size_t n, double low)
{
  std::vector<float> w(n, 0.9f);
  for (std::size_t i = 0; i < static_cast<std::size_t>(low * n); ++i)
    w[i] = 0.1f;
  return w;
}

TEST(AdaptiveRejection, EachCloudDropsWhatItsWeightsCondemn)
{
  const Scene s = street();
  Registration reg;
  EXPECT_EQ(reg.getRejectionThreshold(), 0.0);
  reg.setInputSource(s.source);
  reg.setInputTarget(s.target);
  reg.setMaxCorrespondenceDistance(1.0);
  const std::size_t ns = s.source->size(), nt = s.target->size();
  reg.setSourceWeights(twoLevelWeights(ns, 0.3));
  reg.setTargetWeights(twoLevelWeights(nt, 0.1));
  reg.setRejectionThreshold(0.5);
  Cloud out;
  reg.align(out, s.truth.cast<float>());
  ASSERT_TRUE(reg.hasConverged());
  // Per cloud: the source drops its 30 %, the target its 10 %.
  EXPECT_EQ(reg.getActiveSourceIndices().size(),
            ns - static_cast<std::size_t>(0.3 * ns));
  EXPECT_EQ(reg.getActiveTargetIndices().size(),
            nt - static_cast<std::size_t>(0.1 * nt));
  for (const int i : reg.getActiveSourceIndices())
    EXPECT_GE(i, static_cast<int>(0.3 * ns));
  EXPECT_LT(translationError(reg.getFinalTransformation().cast<double>(), s.truth),
            0.005);

  // A fixed ratio above a cloud's fraction wins for that cloud.
  reg.setRejectionRatio(0.2);
  reg.align(out, s.truth.cast<float>());
  EXPECT_EQ(reg.getActiveSourceIndices().size(),
            ns - static_cast<std::size_t>(0.3 * ns));
  EXPECT_EQ(reg.getActiveTargetIndices().size(),
            nt - static_cast<std::size_t>(0.2 * nt));

  // Weights that condemn everything still leave 10 % to register with.
  reg.setRejectionRatio(0.0);
  reg.setSourceWeights(std::vector<float>(ns, 0.05f));
  reg.align(out, s.truth.cast<float>());
  EXPECT_EQ(reg.getActiveSourceIndices().size(),
            ns - static_cast<std::size_t>(pcl_wgicp::core::kMaxAdaptiveRejection * ns));

  // Without weights (all 1) a threshold drops nothing.
  Registration unweighted;
  unweighted.setInputSource(s.source);
  unweighted.setInputTarget(s.target);
  unweighted.setRejectionThreshold(0.5);
  unweighted.align(out, s.truth.cast<float>());
  EXPECT_EQ(unweighted.getActiveSourceIndices().size(), ns);

  for (const double bad : { -0.1, 1.0, std::numeric_limits<double>::quiet_NaN() }) {
    reg.setRejectionThreshold(bad);
    reg.align(out, s.truth.cast<float>());
    EXPECT_FALSE(reg.hasConverged()) << bad;
    EXPECT_TRUE(reg.getFinalTransformation().allFinite()) << bad;
  }
}

} // namespace

} // namespace test_wgicp_prior_rejection
