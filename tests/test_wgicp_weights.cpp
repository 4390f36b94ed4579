// Weights, rejection and soft correspondences of
// WeightedGeneralizedIterativeClosestPoint.
#include <pcl_wgicp/wgicp.h>

#include "registration_test_utils.h"
#include "synthetic_scene.h"
#include "test_data.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <random>

// This file's own namespace: the unity build compiles several test files together.
namespace test_wgicp_weights
{

using namespace pcl_wgicp_test;
using PointT = pcl::PointXYZ;
using Cloud = pcl::PointCloud<PointT>;
using WGICP = pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<PointT, PointT>;

namespace
{

// Target at the world frame; the source sensor sits at T_true^-1, so aligning
// source -> target should give T_true. The car moves 1.2 m between the scans.
const Eigen::Matrix4d T_true
    = makePose(3.0, 0.5, -0.3, Eigen::Vector3d(0.6, 0.2, 0.05));

struct PassingCar {
  SyntheticScan source, target;
};

PassingCar
makePassingCar()
{
  PassingCar p;
  p.target = makeStreetScan(1, Eigen::Matrix4d::Identity(), Eigen::Vector3d(1.2, 0, 0));
  p.source = makeStreetScan(2, T_true.inverse(), Eigen::Vector3d::Zero());
  return p;
}

std::vector<float>
staticOnly(const SyntheticScan& scan)
{
  std::vector<float> w(scan.is_car.size());
  for (std::size_t i = 0; i < w.size(); ++i)
    w[i] = scan.is_car[i] ? 0.0f : 1.0f;
  return w;
}

} // namespace

TEST(WGICP, ZeroWeightsOnAMovingCarRecoverTheEgoMotion)
{
  const PassingCar p = makePassingCar();
  Cloud out;

  WGICP plain;
  plain.setInputSource(p.source.cloud);
  plain.setInputTarget(p.target.cloud);
  plain.align(out);
  ASSERT_TRUE(plain.hasConverged());
  const Eigen::Matrix4d T_plain = plain.getFinalTransformation().cast<double>();

  WGICP weighted;
  weighted.setInputSource(p.source.cloud);
  weighted.setInputTarget(p.target.cloud);
  weighted.setSourceWeights(staticOnly(p.source));
  weighted.setTargetWeights(staticOnly(p.target));
  weighted.align(out);
  ASSERT_TRUE(weighted.hasConverged());
  const Eigen::Matrix4d T_weighted = weighted.getFinalTransformation().cast<double>();

  // Weighted: the static world alone, within noise. Unweighted: pulled by the car.
  EXPECT_LT(translationError(T_weighted, T_true), 0.01);
  EXPECT_LT(rotationErrorDeg(T_weighted, T_true), 0.05);
  EXPECT_GT(translationError(T_plain, T_true), 0.02);
  EXPECT_GT(translationError(T_plain, T_true),
            5 * translationError(T_weighted, T_true));
}

TEST(WGICP, WeightFieldIsPickedUp)
{
  const PassingCar p = makePassingCar();
  auto withWeights = [](const SyntheticScan& scan) {
    pcl::PointCloud<pcl_wgicp::PointXYZW>::Ptr c(
        new pcl::PointCloud<pcl_wgicp::PointXYZW>);
    for (std::size_t i = 0; i < scan.cloud->size(); ++i) {
      pcl_wgicp::PointXYZW q;
      q.x = (*scan.cloud)[i].x;
      q.y = (*scan.cloud)[i].y;
      q.z = (*scan.cloud)[i].z;
      q.weight = scan.is_car[i] ? 0.0f : 1.0f;
      c->push_back(q);
    }
    return c;
  };
  pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl_wgicp::PointXYZW,
                                                      pcl_wgicp::PointXYZW>
      from_field;
  from_field.setInputSource(withWeights(p.source));
  from_field.setInputTarget(withWeights(p.target));
  pcl::PointCloud<pcl_wgicp::PointXYZW> out_w;
  from_field.align(out_w);
  ASSERT_TRUE(from_field.hasConverged());

  WGICP explicit_weights;
  explicit_weights.setInputSource(p.source.cloud);
  explicit_weights.setInputTarget(p.target.cloud);
  explicit_weights.setSourceWeights(staticOnly(p.source));
  explicit_weights.setTargetWeights(staticOnly(p.target));
  Cloud out;
  explicit_weights.align(out);
  // Same inputs, same arithmetic: the same pose.
  EXPECT_LT(
      (from_field.getFinalTransformation() - explicit_weights.getFinalTransformation())
          .cwiseAbs()
          .maxCoeff(),
      1e-6);
  EXPECT_LT(
      translationError(from_field.getFinalTransformation().cast<double>(), T_true),
      0.01);

  // The PointWeight-cloud overload is the same as the vector one.
  pcl::PointCloud<pcl_wgicp::PointWeight>::Ptr ws(
      new pcl::PointCloud<pcl_wgicp::PointWeight>);
  for (float w : staticOnly(p.source))
    ws->push_back(pcl_wgicp::PointWeight{ w });
  pcl::PointCloud<pcl_wgicp::PointWeight>::Ptr wt(
      new pcl::PointCloud<pcl_wgicp::PointWeight>);
  for (float w : staticOnly(p.target))
    wt->push_back(pcl_wgicp::PointWeight{ w });
  WGICP cloud_weights;
  cloud_weights.setInputSource(p.source.cloud);
  cloud_weights.setInputTarget(p.target.cloud);
  cloud_weights.setSourceWeights(ws);
  cloud_weights.setTargetWeights(wt);
  cloud_weights.align(out);
  EXPECT_EQ(cloud_weights.getFinalTransformation(),
            explicit_weights.getFinalTransformation());
}

TEST(WGICP, RejectionDropsExactlyFloorRN)
{
  const PassingCar p = makePassingCar();
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> ws(p.source.cloud->size()), wt(p.target.cloud->size());
  for (auto& w : ws)
    w = u(rng);
  for (auto& w : wt)
    w = u(rng);
  for (double r : { 0.0, 0.25, 0.5, 0.75, 0.333 }) {
    WGICP reg;
    reg.setInputSource(p.source.cloud);
    reg.setInputTarget(p.target.cloud);
    reg.setSourceWeights(ws);
    reg.setTargetWeights(wt);
    reg.setRejectionRatio(r);
    Cloud out;
    reg.align(out);
    const std::size_t ns = ws.size(), nt = wt.size();
    ASSERT_EQ(reg.getActiveSourceIndices().size(),
              ns - static_cast<std::size_t>(std::floor(r * ns)));
    ASSERT_EQ(reg.getActiveTargetIndices().size(),
              nt - static_cast<std::size_t>(std::floor(r * nt)));
    // The kept points are the highest-weighted ones.
    float min_kept = 1.0f;
    for (int i : reg.getActiveSourceIndices())
      min_kept = std::min(min_kept, ws[i]);
    std::size_t below = 0;
    for (float w : ws)
      below += w < min_kept;
    EXPECT_EQ(below, static_cast<std::size_t>(std::floor(r * ns)));
  }

  // Ties are broken by index: with equal weights the lowest indices go first.
  WGICP reg;
  reg.setInputSource(p.source.cloud);
  reg.setInputTarget(p.target.cloud);
  reg.setRejectionRatio(0.25);
  Cloud out;
  reg.align(out);
  const int dropped = static_cast<int>(std::floor(0.25 * p.source.cloud->size()));
  ASSERT_FALSE(reg.getActiveSourceIndices().empty());
  EXPECT_EQ(reg.getActiveSourceIndices().front(), dropped);
}

TEST(WGICP, IndicesSelectTheSourcePoints)
{
  const PassingCar p = makePassingCar();
  pcl::IndicesPtr static_indices(new pcl::Indices);
  for (std::size_t i = 0; i < p.source.is_car.size(); ++i)
    if (!p.source.is_car[i])
      static_indices->push_back(static_cast<int>(i));
  WGICP reg;
  reg.setInputSource(p.source.cloud);
  reg.setIndices(static_indices);
  reg.setInputTarget(p.target.cloud);
  reg.setTargetWeights(staticOnly(p.target));
  Cloud out;
  reg.align(out);
  ASSERT_TRUE(reg.hasConverged());
  EXPECT_EQ(reg.getActiveSourceIndices().size(), static_indices->size());
  EXPECT_LT(translationError(reg.getFinalTransformation().cast<double>(), T_true),
            0.01);
  // PCL's convention: the output is the whole input cloud, transformed.
  EXPECT_EQ(out.size(), p.source.cloud->size());
}

TEST(WGICP, GivenCovariancesAreHonoured)
{
  const PassingCar p = makePassingCar();
  WGICP reg;
  reg.setInputSource(p.source.cloud);
  reg.setInputTarget(p.target.cloud);
  Cloud out;
  reg.align(out);
  const Eigen::Matrix4f T_own = reg.getFinalTransformation();
  WGICP::MatricesVectorPtr src_cov = reg.getSourceCovariances();
  WGICP::MatricesVectorPtr tgt_cov = reg.getTargetCovariances();
  ASSERT_TRUE(src_cov && tgt_cov);
  ASSERT_EQ(src_cov->size(), p.source.cloud->size());

  // Handing the same covariances to a fresh registration: the same result.
  WGICP reuse;
  reuse.setInputSource(p.source.cloud);
  reuse.setInputTarget(p.target.cloud);
  reuse.setSourceCovariances(src_cov);
  reuse.setTargetCovariances(tgt_cov);
  reuse.align(out);
  EXPECT_EQ(reuse.getFinalTransformation(), T_own);
  EXPECT_EQ(reuse.getSourceCovariances(), src_cov); // used, not recomputed

  // Isotropic covariances turn GICP into point-to-point ICP: a different answer.
  WGICP::MatricesVectorPtr iso(
      new WGICP::MatricesVector(src_cov->size(), Eigen::Matrix3d::Identity()));
  WGICP other;
  other.setInputSource(p.source.cloud);
  other.setInputTarget(p.target.cloud);
  other.setSourceCovariances(iso);
  other.align(out);
  EXPECT_GT((other.getFinalTransformation() - T_own).cwiseAbs().maxCoeff(), 1e-5);
}

namespace
{
// A user's search method that counts its queries.
struct CountingKdTree : public pcl::search::KdTree<PointT> {
  using pcl::search::KdTree<PointT>::nearestKSearch;
  int nearestKSearch(const PointT& p,
                     int k,
                     pcl::Indices& idx,
                     std::vector<float>& sq) const override
  {
    ++queries;
    return pcl::search::KdTree<PointT>::nearestKSearch(p, k, idx, sq);
  }
  mutable std::atomic<long> queries{ 0 };
};
} // namespace

TEST(WGICP, UserSearchMethodIsHonoured)
{
  const PassingCar p = makePassingCar();
  Cloud out;
  WGICP fast;
  fast.setInputSource(p.source.cloud);
  fast.setInputTarget(p.target.cloud);
  fast.setSourceWeights(staticOnly(p.source));
  fast.setTargetWeights(staticOnly(p.target));
  fast.setRejectionRatio(0.1);
  fast.align(out);

  pcl::shared_ptr<CountingKdTree> tree(new CountingKdTree);
  WGICP user;
  user.setSearchMethodTarget(tree);
  user.setInputSource(p.source.cloud);
  user.setInputTarget(p.target.cloud);
  user.setSourceWeights(staticOnly(p.source));
  user.setTargetWeights(staticOnly(p.target));
  user.setRejectionRatio(0.1);
  user.align(out);
  ASSERT_TRUE(user.hasConverged());
  // Covariances (k = 20 per target point) and correspondences went through it.
  EXPECT_GT(tree->queries.load(), static_cast<long>(p.target.cloud->size()));
  // Same neighbours, same answer (up to float round-off in FLANN's distances).
  EXPECT_LT((user.getFinalTransformation() - fast.getFinalTransformation())
                .cwiseAbs()
                .maxCoeff(),
            1e-4);
}

TEST(WGICP, SoftCorrespondencesAgreeWithHardOnTheOutdoorPair)
{
  PCL_WGICP_REQUIRE_DATA("outdoor_pair/251371071.pcd");
  Cloud::Ptr src = voxelize<PointT>(
      loadPcd<PointT>(dataPath("outdoor_pair/251371071.pcd")), 0.25f);
  Cloud::Ptr tgt = voxelize<PointT>(
      loadPcd<PointT>(dataPath("outdoor_pair/251370668.pcd")), 0.25f);
  Cloud out;
  WGICP hard;
  hard.setInputSource(src);
  hard.setInputTarget(tgt);
  hard.align(out);
  ASSERT_TRUE(hard.hasConverged());

  WGICP soft;
  soft.setInputSource(src);
  soft.setInputTarget(tgt);
  soft.setSoftCorrespondences(5);
  soft.align(out);
  ASSERT_TRUE(soft.hasConverged());
  const Eigen::Matrix4d Th = hard.getFinalTransformation().cast<double>();
  const Eigen::Matrix4d Ts = soft.getFinalTransformation().cast<double>();
  EXPECT_LT(translationError(Ts, Th), 0.02);
  EXPECT_LT(rotationErrorDeg(Ts, Th), 0.3);

  for (const WGICP* reg : { &hard, &soft }) {
    const Eigen::Matrix<double, 6, 6> H = reg->getFinalHessian();
    EXPECT_LT((H - H.transpose()).cwiseAbs().maxCoeff(),
              1e-9 * H.cwiseAbs().maxCoeff());
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(H);
    EXPECT_GT(eig.eigenvalues().minCoeff(),
              0.0); // well constrained scene: positive definite
  }
}

} // namespace test_wgicp_weights
