// Bad input to WeightedGeneralizedIterativeClosestPoint: a PCL_ERROR, hasConverged() ==
// false, a finite final transformation, never a crash.
#include <pcl_wgicp/wgicp.h>

#include "registration_test_utils.h"
#include "synthetic_scene.h"

#include <gtest/gtest.h>

#include <functional>
#include <limits>

// This file's own namespace: the unity build compiles several test files together.
namespace test_wgicp_bad_input
{

using namespace pcl_wgicp_test;
using PointT = pcl::PointXYZ;
using Cloud = pcl::PointCloud<PointT>;
using WGICP = pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<PointT, PointT>;

namespace
{

Cloud::Ptr
goodCloud(unsigned seed)
{
  return makeStreetScan(
             seed, Eigen::Matrix4d::Identity(), Eigen::Vector3d::Zero(), 0.01, 300)
      .cloud;
}

/** Runs align after `setup`; checks failure, the error text and a finite pose. */
void
expectCleanFailure(const std::function<void(WGICP&)>& setup, const std::string& message)
{
  WGICP reg;
  reg.setInputSource(goodCloud(1));
  reg.setInputTarget(goodCloud(2));
  testing::internal::CaptureStderr();
  setup(reg);
  Cloud out;
  const Eigen::Matrix4f guess
      = makePose(5, 0, 0, Eigen::Vector3d(0.1, 0, 0)).cast<float>();
  reg.align(out, guess);
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_FALSE(reg.hasConverged()) << message;
  EXPECT_TRUE(reg.getFinalTransformation().allFinite()) << message;
  EXPECT_NE(err.find("pcl_wgicp"), std::string::npos)
      << "no PCL_ERROR for: " << message;
  EXPECT_NE(err.find(message), std::string::npos) << "stderr was: " << err;
}

Cloud::Ptr
nanCloud(std::size_t n)
{
  Cloud::Ptr c(new Cloud);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < n; ++i)
    c->push_back(PointT(nan, nan, nan));
  c->is_dense = false;
  return c;
}

} // namespace

TEST(WGICP, EmptyClouds)
{
  expectCleanFailure([](WGICP& r) { r.setInputSource(Cloud::Ptr(new Cloud)); },
                     "source cloud is empty");
  expectCleanFailure([](WGICP& r) { r.setInputTarget(Cloud::Ptr(new Cloud)); },
                     "target cloud is empty");
}

TEST(WGICP, AllNaNClouds)
{
  expectCleanFailure([](WGICP& r) { r.setInputSource(nanCloud(100)); },
                     "no finite points");
  expectCleanFailure([](WGICP& r) { r.setInputTarget(nanCloud(100)); },
                     "no finite points");
}

TEST(WGICP, SomeNaNPointsAreSkipped)
{
  Cloud::Ptr src = goodCloud(1);
  Cloud::Ptr tgt = goodCloud(2);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < src->size(); i += 17)
    (*src)[i].x = nan;
  for (std::size_t i = 0; i < tgt->size(); i += 13)
    (*tgt)[i].z = std::numeric_limits<float>::infinity();
  src->is_dense = tgt->is_dense = false;
  WGICP reg;
  reg.setInputSource(src);
  reg.setInputTarget(tgt);
  Cloud out;
  reg.align(out);
  EXPECT_TRUE(reg.hasConverged());
  EXPECT_TRUE(reg.getFinalTransformation().allFinite());
  EXPECT_LT(translationError(reg.getFinalTransformation().cast<double>(),
                             Eigen::Matrix4d::Identity()),
            0.02);
}

TEST(WGICP, TinyCloudsAndKLargerThanTheCloud)
{
  Cloud::Ptr three(new Cloud);
  three->push_back(PointT(0, 0, 0));
  three->push_back(PointT(1, 0, 0));
  three->push_back(PointT(0, 1, 0));
  expectCleanFailure([&](WGICP& r) { r.setInputSource(three); },
                     "source cloud has only 3");
  expectCleanFailure([&](WGICP& r) { r.setInputTarget(three); },
                     "k (setCorrespondenceRandomness) is 20");
  expectCleanFailure([](WGICP& r) { r.setCorrespondenceRandomness(100000); },
                     "k (setCorrespondenceRandomness) is 100000");
}

TEST(WGICP, WeightsOfTheWrongSizeOrRange)
{
  const std::size_t n = goodCloud(1)->size();
  expectCleanFailure(
      [&](WGICP& r) { r.setSourceWeights(std::vector<float>(n - 1, 1.0f)); },
      "source weights have");
  expectCleanFailure([&](WGICP& r) { r.setTargetWeights(std::vector<float>(3, 1.0f)); },
                     "target weights have 3 entries");
  auto with = [n](float bad) {
    std::vector<float> w(n, 1.0f);
    w[n / 2] = bad;
    return w;
  };
  expectCleanFailure([&](WGICP& r) { r.setSourceWeights(with(std::nanf(""))); },
                     "must be finite and in [0, 1]");
  expectCleanFailure([&](WGICP& r) { r.setSourceWeights(with(-0.5f)); },
                     "must be finite and in [0, 1]");
  expectCleanFailure([&](WGICP& r) { r.setSourceWeights(with(1.5f)); },
                     "must be finite and in [0, 1]");
  // Zero weight everywhere leaves nothing to align.
  expectCleanFailure([&](WGICP& r) { r.setSourceWeights(std::vector<float>(n, 0.0f)); },
                     "too few correspondences");
}

TEST(WGICP, RejectionRatioOutOfRange)
{
  expectCleanFailure([](WGICP& r) { r.setRejectionRatio(-0.1); }, "rejection ratio");
  expectCleanFailure([](WGICP& r) { r.setRejectionRatio(1.0); }, "rejection ratio");
}

TEST(WGICP, WrongCovariancesAndSettings)
{
  expectCleanFailure(
      [](WGICP& r) {
        r.setSourceCovariances(WGICP::MatricesVectorPtr(new WGICP::MatricesVector(5)));
      },
      "source covariances have 5 entries");
  expectCleanFailure([](WGICP& r) { r.setSoftCorrespondences(0); },
                     "soft correspondences");
  expectCleanFailure([](WGICP& r) { r.setSoftCorrespondenceScale(-1.0); }, "tau");
  expectCleanFailure([](WGICP& r) { r.setMaxCorrespondenceDistance(1e-9); },
                     "too few correspondences");
}

TEST(WGICP, NotConvergedWhenTheIterationLimitIsHit)
{
  WGICP reg;
  reg.setInputSource(goodCloud(1));
  reg.setInputTarget(goodCloud(2));
  reg.setMaximumIterations(1);
  Cloud out;
  reg.align(out, makePose(8, 0, 0, Eigen::Vector3d(0.8, 0.3, 0)).cast<float>());
  EXPECT_FALSE(reg.hasConverged());
  EXPECT_EQ(reg.getSolverStatus(), pcl_wgicp::core::LmStatus::max_iterations);
  EXPECT_TRUE(reg.getFinalTransformation().allFinite());
  // pcl::GeneralizedIterativeClosestPoint reports this case as converged.
}

TEST(WGICP, NoTargetGiven)
{
  WGICP reg;
  reg.setInputSource(goodCloud(1));
  Cloud out;
  testing::internal::CaptureStderr();
  reg.align(out);
  testing::internal::GetCapturedStderr();
  EXPECT_FALSE(reg.hasConverged());
}

} // namespace test_wgicp_bad_input
