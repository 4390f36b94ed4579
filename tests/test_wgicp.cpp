// WeightedGeneralizedIterativeClosestPoint as a drop-in for
// pcl::GeneralizedIterativeClosestPoint: PCL's own GICP checks, accuracy on a real
// outdoor pair, parity with pcl::GICP.
#include <pcl_wgicp/pcl_gicp.h>
#include <pcl_wgicp/wgicp.h>

#include "registration_test_utils.h"
#include "test_data.h"

#include <pcl/common/transforms.h>

#include <gtest/gtest.h>

// This file's own namespace: the unity build compiles several test files together.
namespace test_wgicp
{

using namespace pcl_wgicp_test;
using PointT = pcl::PointXYZ;
using Cloud = pcl::PointCloud<PointT>;
using WGICP = pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<PointT, PointT>;

namespace
{

struct OutdoorPair {
  Cloud::Ptr source, target;
  Eigen::Matrix4d reference;
};

OutdoorPair
loadOutdoorPair(float leaf)
{
  OutdoorPair p;
  p.source
      = voxelize<PointT>(loadPcd<PointT>(dataPath("outdoor_pair/251371071.pcd")), leaf);
  p.target
      = voxelize<PointT>(loadPcd<PointT>(dataPath("outdoor_pair/251370668.pcd")), leaf);
  p.reference = readMatrix4(dataPath("outdoor_pair/T_target_source.txt"));
  return p;
}

Eigen::Matrix4d
alignWgicp(const OutdoorPair& p, const Eigen::Matrix4d& guess, int threads = 2)
{
  WGICP reg;
  reg.setNumberOfThreads(threads);
  reg.setInputSource(p.source);
  reg.setInputTarget(p.target);
  Cloud out;
  reg.align(out, guess.cast<float>());
  EXPECT_TRUE(reg.hasConverged());
  return reg.getFinalTransformation().cast<double>();
}

} // namespace

// PCL's test_registration GICP checks, on PCL's bunny clouds.
TEST(WGICP, PclBunnyFitnessAndCaching)
{
  PCL_WGICP_REQUIRE_DATA("pcl_test/bun0.pcd");
  Cloud::Ptr src = loadPcd<PointT>(dataPath("pcl_test/bun0.pcd"));
  Cloud::Ptr tgt = loadPcd<PointT>(dataPath("pcl_test/bun4.pcd"));
  ASSERT_EQ(src->size(), 397u);
  Cloud output;

  WGICP reg;
  reg.setInputSource(src);
  reg.setInputTarget(tgt);
  reg.setMaximumIterations(50);
  reg.setTransformationEpsilon(1e-8);
  reg.align(output);
  EXPECT_EQ(output.size(), src->size());
  EXPECT_LT(reg.getFitnessScore(), 1e-4);

  // The four kd-tree caching combinations of PCL's test; with force_cache off
  // the trees are given the wrong (no) input and must be fed by the registration.
  for (int iter = 0; iter < 4; iter++) {
    const bool force_cache = static_cast<bool>(iter / 2);
    const bool force_cache_reciprocal = static_cast<bool>(iter % 2);
    pcl::search::KdTree<PointT>::Ptr tree(new pcl::search::KdTree<PointT>);
    if (force_cache)
      tree->setInputCloud(tgt);
    reg.setSearchMethodTarget(tree, force_cache);
    pcl::search::KdTree<PointT>::Ptr tree_recip(new pcl::search::KdTree<PointT>);
    if (force_cache_reciprocal)
      tree_recip->setInputCloud(src);
    reg.setSearchMethodSource(tree_recip, force_cache_reciprocal);
    reg.align(output);
    EXPECT_EQ(output.size(), src->size());
    EXPECT_LT(reg.getFitnessScore(), 1e-3) << "caching combination " << iter;
  }

  // The guess test, asserting on the registration that used the guess.
  Eigen::Isometry3f transform
      = Eigen::Isometry3f(Eigen::AngleAxisf(0.25 * M_PI, Eigen::Vector3f::UnitX())
                          * Eigen::AngleAxisf(0.50 * M_PI, Eigen::Vector3f::UnitY())
                          * Eigen::AngleAxisf(0.33 * M_PI, Eigen::Vector3f::UnitZ()));
  transform.translation() = Eigen::Vector3f(0.1, 0.2, 0.3);
  Cloud::Ptr transformed_tgt(new Cloud);
  pcl::transformPointCloud(*tgt, *transformed_tgt, transform.matrix());

  WGICP reg_guess;
  reg_guess.setInputSource(src);
  reg_guess.setInputTarget(transformed_tgt);
  reg_guess.setMaximumIterations(50);
  reg_guess.setTransformationEpsilon(1e-8);
  reg_guess.align(output, transform.matrix());
  EXPECT_EQ(output.size(), src->size());
  EXPECT_LT(reg_guess.getFitnessScore(), 1e-4);
}

TEST(WGICP, BaseClassFitnessScoreThroughLazyTree)
{
  PCL_WGICP_REQUIRE_DATA("pcl_test/bun0.pcd");
  Cloud::Ptr src = loadPcd<PointT>(dataPath("pcl_test/bun0.pcd"));
  Cloud::Ptr tgt = loadPcd<PointT>(dataPath("pcl_test/bun4.pcd"));
  WGICP::Ptr reg(new WGICP);
  pcl::Registration<PointT, PointT>::Ptr base = reg;
  base->setInputSource(src);
  base->setInputTarget(tgt);
  Cloud output;
  base->align(output);
  // Through the base class the PCL tree is queried; it must hold the target.
  EXPECT_NEAR(base->getFitnessScore(), reg->getFitnessScore(), 1e-9);
  EXPECT_LT(base->getFitnessScore(), 1e-4);
}

TEST(WGICP, OutdoorPairMatchesReferenceAtFineVoxel)
{
  PCL_WGICP_REQUIRE_DATA("outdoor_pair/251371071.pcd");
  const OutdoorPair p = loadOutdoorPair(0.1f);
  const Eigen::Matrix4d T = alignWgicp(p, Eigen::Matrix4d::Identity());
  // The two published references differ by 1.9 cm / 0.23 deg. GICP's optimum at this
  // voxel (ours and pcl::GICP's alike: 0.318 and 0.314 deg) sits slightly outside
  // 0.3 deg of T_target_source and well inside it of relative.txt.
  EXPECT_LT(translationError(T, p.reference), 0.03);
  EXPECT_LT(rotationErrorDeg(T, p.reference), 0.35);
  const Eigen::Matrix4d other = readMatrix4(dataPath("outdoor_pair/relative.txt"));
  EXPECT_LT(translationError(T, other), 0.03);
  EXPECT_LT(rotationErrorDeg(T, other), 0.3);
}

TEST(WGICP, MatchesPclGicpWithoutWeights)
{
  PCL_WGICP_REQUIRE_DATA("outdoor_pair/251371071.pcd");
  const OutdoorPair p = loadOutdoorPair(0.25f);
  pcl::GeneralizedIterativeClosestPoint<PointT, PointT> pcl_gicp;
  pcl_gicp.setInputSource(p.source);
  pcl_gicp.setInputTarget(p.target);
  Cloud out;
  pcl_gicp.align(out);
  const Eigen::Matrix4d T_pcl = pcl_gicp.getFinalTransformation().cast<double>();
  const Eigen::Matrix4d T = alignWgicp(p, Eigen::Matrix4d::Identity());
  EXPECT_LT(translationError(T, T_pcl), 0.005);
  EXPECT_LT(rotationErrorDeg(T, T_pcl), 0.1);
}

TEST(WGICP, ConvergesFromForwardInverseAndPerturbedGuesses)
{
  PCL_WGICP_REQUIRE_DATA("outdoor_pair/251371071.pcd");
  const OutdoorPair p = loadOutdoorPair(0.25f);
  const Eigen::Matrix4d T0 = alignWgicp(p, Eigen::Matrix4d::Identity());

  // Perturbed guesses around the solution, up to 1 m and 10 degrees.
  const Eigen::Matrix4d perturbations[] = {
    makePose(10.0, 0.0, 0.0, Eigen::Vector3d(1.0, 0.0, 0.0)),
    makePose(-10.0, 0.0, 0.0, Eigen::Vector3d(0.0, -1.0, 0.0)),
    makePose(6.0, 3.0, -3.0, Eigen::Vector3d(0.5, 0.5, 0.3)),
    makePose(0.0, 0.0, 0.0, Eigen::Vector3d(-0.7, 0.7, 0.0)),
  };
  for (const auto& P : perturbations) {
    const Eigen::Matrix4d T = alignWgicp(p, P * T0);
    EXPECT_LT(translationError(T, T0), 0.01);
    EXPECT_LT(rotationErrorDeg(T, T0), 0.1);
  }

  // Inverse problem: target -> source gives the inverse transform.
  OutdoorPair inv{ p.target, p.source, p.reference.inverse() };
  const Eigen::Matrix4d Ti = alignWgicp(inv, Eigen::Matrix4d::Identity());
  EXPECT_LT(translationError(Ti, T0.inverse()), 0.02);
  EXPECT_LT(rotationErrorDeg(Ti, T0.inverse()), 0.15);
}

TEST(WGICP, ThreadCountDoesNotChangeTheResult)
{
  PCL_WGICP_REQUIRE_DATA("outdoor_pair/251371071.pcd");
  const OutdoorPair p = loadOutdoorPair(0.5f);
  const Eigen::Matrix4d T1 = alignWgicp(p, Eigen::Matrix4d::Identity(), 1);
  const Eigen::Matrix4d T2 = alignWgicp(p, Eigen::Matrix4d::Identity(), 2);
  EXPECT_LT((T1 - T2).cwiseAbs().maxCoeff(), 1e-9);
  const Eigen::Matrix4d T2b = alignWgicp(p, Eigen::Matrix4d::Identity(), 2);
  EXPECT_EQ(T2, T2b);
}

} // namespace test_wgicp
