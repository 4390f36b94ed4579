// One state per cloud: swapSourceAndTarget() hands the previous frame over as the
// next target without rebuilding its tree or covariances, and a PointWeightEstimation
// hands its kd-tree and covariances to the registration so no cloud gets two trees.
#include <pcl_wgicp/point_weight_estimation.h>
#include <pcl_wgicp/wgicp.h>

#include "registration_test_utils.h"
#include "synthetic_scene.h"

#include <gtest/gtest.h>

// This file's own namespace: the unity build compiles several test files together.
namespace test_wgicp_cloud_state
{

using namespace pcl_wgicp_test;
using PointT = pcl::PointXYZ;
using Cloud = pcl::PointCloud<PointT>;
using WGICP
    = pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<PointT, PointT, double>;

namespace
{

/** Three scans of the street along a short trajectory. */
std::vector<Cloud::Ptr>
makeSequence()
{
  std::vector<Cloud::Ptr> scans;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Matrix4d world_from_sensor
        = makePose(3.0 * k, 0.0, 0.0, Eigen::Vector3d(0.5 * k, 0.1 * k, 0.0));
    scans.push_back(
        makeStreetScan(
            10 + k, world_from_sensor.inverse(), Eigen::Vector3d::Zero(), 0.01, 500)
            .cloud);
  }
  return scans;
}

Eigen::Matrix4d
alignFresh(const Cloud::Ptr& source, const Cloud::Ptr& target)
{
  WGICP reg;
  reg.setNumberOfThreads(2);
  reg.setInputSource(source);
  reg.setInputTarget(target);
  Cloud out;
  reg.align(out);
  EXPECT_TRUE(reg.hasConverged());
  return reg.getFinalTransformation();
}

} // namespace

// An odometry loop with swap: the same poses as fresh registrations, and the
// previous source's tree and covariances serve as the next target's.
TEST(WgicpCloudState, SwapReusesTheSourceAsTarget)
{
  const std::vector<Cloud::Ptr> scans = makeSequence();
  WGICP reg;
  reg.setNumberOfThreads(2);
  reg.setInputTarget(scans[0]);
  reg.setInputSource(scans[1]);
  Cloud out;
  reg.align(out);
  ASSERT_TRUE(reg.hasConverged());
  EXPECT_EQ(reg.getFinalTransformation(), alignFresh(scans[1], scans[0]));

  const auto source_tree = reg.getSourceSearchTree();
  const auto source_covariances = reg.getSourceCovariances();
  ASSERT_TRUE(source_tree);
  ASSERT_TRUE(source_covariances);
  EXPECT_EQ(reg.getCore().source().tree_builds, 1);

  reg.swapSourceAndTarget();
  EXPECT_EQ(reg.getInputTarget(), scans[1]);
  EXPECT_EQ(reg.getInputSource(), scans[0]);
  EXPECT_FALSE(reg.hasConverged());
  reg.setInputSource(scans[2]);
  reg.align(out);
  ASSERT_TRUE(reg.hasConverged());
  // Bit-identical to registering scan 2 against scan 1 from scratch.
  EXPECT_EQ(reg.getFinalTransformation(), alignFresh(scans[2], scans[1]));
  // Not rebuilt: the very same tree and covariance objects, no new tree build.
  EXPECT_EQ(reg.getTargetSearchTree(), source_tree);
  EXPECT_EQ(reg.getTargetCovariances(), source_covariances);
  EXPECT_EQ(reg.getCore().target().tree_builds, 1);
  // Gradients work after a swap.
  reg.setTransformationEpsilon(1e-10);
  reg.setRotationEpsilon(1e-10);
  reg.align(out);
  ASSERT_TRUE(reg.hasConverged());
  EXPECT_TRUE(reg.computeGradients());
}

TEST(WgicpCloudState, SwapNeedsBothClouds)
{
  WGICP reg;
  reg.setInputSource(makeSequence()[0]);
  reg.swapSourceAndTarget(); // PCL_ERROR, nothing swapped
  EXPECT_TRUE(reg.getInputSource());
  EXPECT_FALSE(reg.getInputTarget());
}

// A nearest-neighbour model's PointWeightEstimation (the shipped wgicp_knn model) hands
// its tree and covariances to the registration: the same result as computing them
// there, and the registration builds no tree of its own. (The default, cell model
// builds neither: WgicpCloudState.RejectionComputesCovariancesOnlyForKeptPoints.)
TEST(WgicpCloudState, WeightEstimationHandsOverTreeAndCovariances)
{
  const std::vector<Cloud::Ptr> scans = makeSequence();
  std::shared_ptr<const pcl_wgicp::core::KdTree> trees[2];
  pcl_wgicp::core::Matrix3dVector covariances[2];
  WGICP handed;
  handed.setNumberOfThreads(2);
  handed.setInputSource(scans[1]);
  handed.setInputTarget(scans[0]);
  for (int c = 0; c < 2; ++c) {
    pcl_wgicp::PointWeightEstimation<PointT> est;
    est.setModel("wgicp_knn.wgnn");
    est.setInputCloud(scans[1 - c]);
    pcl::PointCloud<pcl_wgicp::PointWeight> weights;
    est.compute(weights);
    ASSERT_EQ(weights.size(), scans[1 - c]->size());
    trees[c] = est.getSearchTree();
    ASSERT_TRUE(trees[c]);
    EXPECT_EQ(trees[c]->size(), scans[1 - c]->size());
    if (c == 0) {
      handed.setSourceSearchTree(trees[c]);
      handed.setSourceCovariances(est.getCovariances());
    } else {
      handed.setTargetSearchTree(trees[c]);
      handed.setTargetCovariances(est.getCovariances());
    }
  }
  Cloud out;
  handed.align(out);
  ASSERT_TRUE(handed.hasConverged());
  EXPECT_EQ(handed.getSourceSearchTree(), trees[0]);
  EXPECT_EQ(handed.getTargetSearchTree(), trees[1]);
  EXPECT_EQ(handed.getCore().source().tree_builds, 0);
  EXPECT_EQ(handed.getCore().target().tree_builds, 0);
  EXPECT_EQ(handed.getFinalTransformation(), alignFresh(scans[1], scans[0]));
}

// A tree of another cloud is refused with a clear failure, not used.
TEST(WgicpCloudState, MismatchedTreeIsRefused)
{
  const std::vector<Cloud::Ptr> scans = makeSequence();
  Cloud::Ptr small(new Cloud);
  for (std::size_t i = 0; i < 100; ++i)
    small->push_back((*scans[0])[i]);
  pcl_wgicp::core::KdTree::Points points;
  for (const auto& p : *small)
    points.emplace_back(p.x, p.y, p.z);
  auto tree = std::make_shared<pcl_wgicp::core::KdTree>();
  tree->build(points);
  WGICP reg;
  reg.setInputSource(scans[1]);
  reg.setInputTarget(scans[0]);
  reg.setTargetSearchTree(tree);
  Cloud out;
  reg.align(out);
  EXPECT_FALSE(reg.hasConverged());
}

// With rejection the registration computes covariances only for the points it keeps,
// exactly those of the full clouds, so the pose is bit-identical to handing it every
// covariance; a swap computes the ones the next alignment's active set still lacks.
TEST(WgicpCloudState, RejectionComputesCovariancesOnlyForKeptPoints)
{
  const std::vector<Cloud::Ptr> scans = makeSequence();
  std::vector<std::vector<float>> weights(scans.size());
  for (std::size_t c = 0; c < scans.size(); ++c)
    for (std::size_t i = 0; i < scans[c]->size(); ++i)
      weights[c].push_back(static_cast<float>((i * 7919 + c * 104729) % 1000)
                           / 1000.0f);
  // A registration of scan `source` against scan `target` that rejects by the weights.
  const auto setUp
      = [&](WGICP& r, int source, int target, double ratio, unsigned threads) {
          r.setNumberOfThreads(threads);
          r.setRejectionRatio(ratio);
          r.setInputSource(scans[source]);
          r.setInputTarget(scans[target]);
          r.setSourceWeights(weights[source]);
          r.setTargetWeights(weights[target]);
        };
  WGICP full; // every covariance computed up front, then handed in
  full.setNumberOfThreads(2);
  full.setInputSource(scans[1]);
  full.setInputTarget(scans[0]);
  Cloud out;
  full.align(out);
  const auto all_source = full.getSourceCovariances();
  const auto all_target = full.getTargetCovariances();
  full.setRejectionRatio(0.5);
  full.setSourceWeights(weights[1]);
  full.setTargetWeights(weights[0]);
  full.align(out);
  ASSERT_TRUE(full.hasConverged());

  WGICP reg;
  setUp(reg, 1, 0, 0.5, 2);
  reg.align(out);
  ASSERT_TRUE(reg.hasConverged());
  EXPECT_EQ(reg.getFinalTransformation(), full.getFinalTransformation());
  const auto counted = [](const WGICP::MatricesVector& c) {
    std::size_t computed = 0;
    for (const auto& m : c)
      computed += m.allFinite() ? 1 : 0;
    return computed;
  };
  const auto& active = reg.getCore().source().active;
  EXPECT_EQ(counted(*reg.getSourceCovariances()), active.size());
  EXPECT_EQ(counted(*reg.getTargetCovariances()), reg.getCore().target().active.size());
  EXPECT_LT(active.size(), scans[1]->size() * 6 / 10);
  for (const int i : active)
    ASSERT_EQ((*reg.getSourceCovariances())[i], (*all_source)[i]) << i;

  // Partial covariances handed to another registration are accepted where it needs
  // them (the same active set).
  WGICP handed;
  setUp(handed, 1, 0, 0.5, 1);
  handed.setSourceCovariances(reg.getSourceCovariances());
  handed.setTargetCovariances(reg.getTargetCovariances());
  handed.align(out);
  ASSERT_TRUE(handed.hasConverged());
  EXPECT_EQ(handed.getFinalTransformation(), full.getFinalTransformation());
  // ... but not where an entry it needs is missing: without rejection every point is
  // active.
  handed.setRejectionRatio(0.0);
  handed.setSourceCovariances(reg.getSourceCovariances());
  handed.align(out);
  EXPECT_FALSE(handed.hasConverged());

  // Swap, then a lower ratio: the target (scan 1) needs covariances it did not have as
  // a source; they are computed, and the pose equals a fresh registration's.
  reg.swapSourceAndTarget();
  reg.setRejectionRatio(0.25);
  reg.setInputSource(scans[2]);
  reg.setSourceWeights(weights[2]);
  reg.align(out);
  ASSERT_TRUE(reg.hasConverged());
  EXPECT_EQ(counted(*reg.getTargetCovariances()), reg.getCore().target().active.size());
  WGICP fresh;
  setUp(fresh, 2, 1, 0.25, 2);
  fresh.align(out);
  EXPECT_EQ(reg.getFinalTransformation(), fresh.getFinalTransformation());
}

} // namespace test_wgicp_cloud_state
