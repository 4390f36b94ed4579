// WeightedGeneralizedIterativeClosestPoint::computeGradients / backpropagate
// through the class API (Scalar = double, pcl::PointXYZ) on a synthetic room.
#include <pcl_wgicp/core/implicit_gradient.h>
#include <pcl_wgicp/core/se3.h>
#include <pcl_wgicp/core/training_losses.h>
#include <pcl_wgicp/wgicp.h>

#include <pcl/console/print.h>
#include <pcl/point_types.h>

#include <gtest/gtest.h>

#include <random>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_wgicp_gradients
{

namespace
{

using PointT = pcl::PointXYZ;
using Cloud = pcl::PointCloud<PointT>;
using WGICP
    = pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<PointT, PointT, double>;
using WGICPf
    = pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<PointT, PointT, float>;
using pcl_wgicp::core::Vector6d;

/** A point on a floor, two walls, a box and a slanted panel, in metres. */
Eigen::Vector3d
roomPoint(std::mt19937& rng)
{
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double a = u(rng), b = u(rng), which = u(rng);
  if (which < 0.35)
    return { -3.0 + 6.0 * a, -3.0 + 6.0 * b, 0.0 };
  if (which < 0.55)
    return { 3.0, -3.0 + 6.0 * a, 2.5 * b };
  if (which < 0.75)
    return { -3.0 + 6.0 * a, 3.0, 2.5 * b };
  if (which < 0.9)
    return a < 0.5 ? Eigen::Vector3d(-1.5 + 2.0 * a, -1.5 + b, 1.0)
                   : Eigen::Vector3d(-1.5 + b, -1.5, 2.0 * (a - 0.5));
  return { -2.5 + 1.5 * a, 1.0 + b, 0.4 + 0.5 * a + 0.3 * b };
}

struct Pair {
  Cloud::Ptr source{ new Cloud }, target{ new Cloud };
  std::vector<float> wa, wb;
  Eigen::Matrix4d T_gt = Eigen::Matrix4d::Identity();
};

Pair
makePair(int n, unsigned seed = 22)
{
  Pair p;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.005);
  std::uniform_real_distribution<float> weight(0.4f, 1.0f);
  p.T_gt = pcl_wgicp::core::leftPerturb(
      (Vector6d() << 0.02, -0.03, 0.05, 0.15, -0.1, 0.05).finished(),
      Eigen::Matrix4d::Identity());
  const Eigen::Matrix4d inv = p.T_gt.inverse();
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d w
        = roomPoint(rng) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const Eigen::Vector3d a
        = inv.topLeftCorner<3, 3>() * w + inv.topRightCorner<3, 1>();
    p.source->push_back(PointT(static_cast<float>(a.x()),
                               static_cast<float>(a.y()),
                               static_cast<float>(a.z())));
    p.wa.push_back(weight(rng));
    const Eigen::Vector3d b
        = roomPoint(rng) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    p.target->push_back(PointT(static_cast<float>(b.x()),
                               static_cast<float>(b.y()),
                               static_cast<float>(b.z())));
    p.wb.push_back(weight(rng));
  }
  return p;
}

template <typename Reg>
void
configure(Reg& reg, const Pair& p, int k_d, double epsilon = 1e-12)
{
  reg.setNumberOfThreads(2);
  reg.setInputSource(p.source);
  reg.setInputTarget(p.target);
  reg.setSourceWeights(p.wa);
  reg.setTargetWeights(p.wb);
  reg.setSoftCorrespondences(k_d);
  reg.setSoftCorrespondenceScale(0.5);
  reg.setMaxCorrespondenceDistance(2.0);
  reg.setTransformationEpsilon(epsilon);
  reg.setRotationEpsilon(epsilon);
}

bool
allFinite(const WGICP& reg)
{
  return reg.getPoseJacobianSourceWeights().allFinite()
         && reg.getPoseJacobianTargetWeights().allFinite()
         && reg.getPoseJacobianSourcePoints().allFinite();
}

class WgicpGradients : public ::testing::TestWithParam<int>
{
};

} // namespace

// Shapes, validity diagnostics and backpropagate == J^T dL/dxi.
TEST_P(WgicpGradients, TightAlignGivesConsistentGradients)
{
  const Pair p = makePair(300);
  WGICP reg;
  configure(reg, p, GetParam());
  Cloud out;
  reg.align(out);
  ASSERT_TRUE(reg.hasConverged()) << pcl_wgicp::core::toString(reg.getSolverStatus());
  ASSERT_TRUE(reg.computeGradients());
  EXPECT_LE(reg.getGradientStepNorm(), pcl_wgicp::core::kMaxFixedPointStep);
  EXPECT_GE(reg.getGradientReciprocalCondition(),
            pcl_wgicp::core::kMinReciprocalCondition);
  const Eigen::MatrixXd& Jwa = reg.getPoseJacobianSourceWeights();
  const Eigen::MatrixXd& Jwb = reg.getPoseJacobianTargetWeights();
  const Eigen::MatrixXd& Ja = reg.getPoseJacobianSourcePoints();
  ASSERT_EQ(Jwa.rows(), 6);
  ASSERT_EQ(Jwa.cols(), 300);
  ASSERT_EQ(Jwb.rows(), 6);
  ASSERT_EQ(Jwb.cols(), 300);
  ASSERT_EQ(Ja.rows(), 6);
  ASSERT_EQ(Ja.cols(), 900);
  EXPECT_TRUE(allFinite(reg));
  EXPECT_GT(Jwa.norm(), 0.0);
  EXPECT_GT(Jwb.norm(), 0.0);
  EXPECT_GT(Ja.norm(), 0.0);

  const Eigen::Matrix4d T = reg.getFinalTransformation();
  const pcl_wgicp::core::PoseLoss loss = pcl_wgicp::core::frobeniusPoseLoss(T, p.T_gt);
  const Vector6d dL_dxi = pcl_wgicp::core::leftPerturbationGradient(loss.gradient, T);
  const WGICP::WeightGradients g = reg.backpropagate(loss.gradient);
  ASSERT_TRUE(g.valid);
  const Eigen::VectorXd ja = Jwa.transpose() * dL_dxi, jb = Jwb.transpose() * dL_dxi;
  ASSERT_EQ(g.source.size(), 300);
  ASSERT_EQ(g.target.size(), 300);
  EXPECT_LE((g.source - ja).norm(), 1e-10 * ja.norm());
  EXPECT_LE((g.target - jb).norm(), 1e-10 * jb.norm());
}

// End to end: re-align after changing one weight (warm-started at T*) and
// compare the pose change with the Jacobian column. The solver's own
// tolerance (1e-12) and the float weights bound the agreement, hence 1e-3.
TEST_P(WgicpGradients, JacobianPredictsRealignment)
{
  const Pair p = makePair(300);
  WGICP reg;
  configure(reg, p, GetParam());
  Cloud out;
  reg.align(out);
  ASSERT_TRUE(reg.hasConverged());
  ASSERT_TRUE(reg.computeGradients());
  const Eigen::Matrix4d T0 = reg.getFinalTransformation();
  const Eigen::MatrixXd Jwa = reg.getPoseJacobianSourceWeights();
  const Eigen::MatrixXd Jwb = reg.getPoseJacobianTargetWeights();
  auto realign = [&](const std::vector<float>& wa, const std::vector<float>& wb) {
    WGICP r;
    configure(r, p, GetParam());
    r.setSourceWeights(wa);
    r.setTargetWeights(wb);
    Cloud o;
    r.align(o, T0);
    EXPECT_TRUE(r.hasConverged());
    return Eigen::Matrix4d(r.getFinalTransformation());
  };
  const float h = 1.0f / 256.0f; // exact in float for weights in [0.4, 1]
  for (int k : { 3, 77, 150 }) {
    std::vector<float> wa = p.wa;
    wa[k] = p.wa[k] + h;
    const Eigen::Matrix4d Tp = realign(wa, p.wb);
    wa[k] = p.wa[k] - h;
    const Eigen::Matrix4d Tm = realign(wa, p.wb);
    const Vector6d fd = (pcl_wgicp::core::logSE3(Tp * T0.inverse())
                         - pcl_wgicp::core::logSE3(Tm * T0.inverse()))
                        / (2.0 * h);
    EXPECT_LE((fd - Jwa.col(k)).norm(), 1e-3 * fd.norm()) << "source weight " << k;
  }
  // The most influential target weight.
  Eigen::Index j = 0;
  Jwb.colwise().norm().maxCoeff(&j);
  std::vector<float> wb = p.wb;
  wb[j] = p.wb[j] + h;
  const Eigen::Matrix4d Tp = realign(p.wa, wb);
  wb[j] = p.wb[j] - h;
  const Eigen::Matrix4d Tm = realign(p.wa, wb);
  const Vector6d fd = (pcl_wgicp::core::logSE3(Tp * T0.inverse())
                       - pcl_wgicp::core::logSE3(Tm * T0.inverse()))
                      / (2.0 * h);
  EXPECT_LE((fd - Jwb.col(j)).norm(), 1e-3 * fd.norm()) << "target weight " << j;
}

// Rejected points (setRejectionRatio) get zero columns.
TEST_P(WgicpGradients, RejectedPointsHaveZeroColumns)
{
  const Pair p = makePair(300);
  WGICP reg;
  configure(reg, p, GetParam());
  reg.setRejectionRatio(0.2);
  Cloud out;
  reg.align(out);
  ASSERT_TRUE(reg.hasConverged());
  ASSERT_TRUE(reg.computeGradients());
  std::vector<char> source_active(300, 0), target_active(300, 0);
  for (int i : reg.getActiveSourceIndices())
    source_active[i] = 1;
  for (int j : reg.getActiveTargetIndices())
    target_active[j] = 1;
  int rejected_source = 0, rejected_target = 0, nonzero_active = 0;
  for (int i = 0; i < 300; ++i) {
    if (!source_active[i]) {
      ++rejected_source;
      EXPECT_EQ(reg.getPoseJacobianSourceWeights().col(i).norm(), 0.0) << i;
      EXPECT_EQ(reg.getPoseJacobianSourcePoints().middleCols<3>(3 * i).norm(), 0.0)
          << i;
    } else if (reg.getPoseJacobianSourceWeights().col(i).norm() > 0.0) {
      ++nonzero_active;
    }
    if (!target_active[i]) {
      ++rejected_target;
      EXPECT_EQ(reg.getPoseJacobianTargetWeights().col(i).norm(), 0.0) << i;
    }
  }
  EXPECT_EQ(rejected_source, 60);
  EXPECT_EQ(rejected_target, 60);
  EXPECT_GT(nonzero_active, 200);
  const WGICP::WeightGradients g = reg.backpropagate(Eigen::Matrix4d::Ones());
  ASSERT_TRUE(g.valid);
  for (int i = 0; i < 300; ++i) {
    if (!source_active[i]) {
      EXPECT_EQ(g.source[i], 0.0);
    }
    if (!target_active[i]) {
      EXPECT_EQ(g.target[i], 0.0);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(WGICP,
                         WgicpGradients,
                         ::testing::Values(1, 4),
                         [](const ::testing::TestParamInfo<int>& info) {
                           return info.param == 1 ? std::string("Hard")
                                                  : std::string("Soft");
                         });

// Not converged, loosely converged, degenerate or never aligned: false, and
// nothing returned contains a NaN.
TEST(WGICP, GradientsRefusedWhenInvalid)
{
  // The refusals print PCL_ERRORs naming the reason; keep them visible in the log.
  const Pair p = makePair(300);
  {
    WGICP reg;
    EXPECT_FALSE(reg.computeGradients()); // no align
    EXPECT_FALSE(reg.backpropagate(Eigen::Matrix4d::Ones()).valid);
  }
  {
    WGICP reg;
    configure(reg, p, 4);
    reg.setMaximumIterations(1);
    Cloud out;
    reg.align(out);
    ASSERT_FALSE(reg.hasConverged());
    EXPECT_FALSE(reg.computeGradients());
    EXPECT_TRUE(allFinite(reg));
    EXPECT_EQ(reg.getPoseJacobianSourceWeights().cols(), 300);
    const WGICP::WeightGradients g = reg.backpropagate(Eigen::Matrix4d::Ones());
    EXPECT_FALSE(g.valid);
    EXPECT_TRUE(g.source.allFinite() && g.target.allFinite());
    EXPECT_EQ(g.source.size(), 300);
  }
  {
    // Hard correspondences can have no fixed point at all: on this scene the
    // neighbour sets cycle (the pose alternates by ~2e-4 without the freeze,
    // test_wgicp_core pins that). The solver freezes the sets at the cycle and
    // converges on them; the gradient of that frozen-set optimum exists.
    const Pair cyclic = makePair(300, 21);
    WGICP reg;
    configure(reg, cyclic, 1);
    Cloud out;
    reg.align(out);
    ASSERT_TRUE(reg.hasConverged()) << pcl_wgicp::core::toString(reg.getSolverStatus());
    EXPECT_TRUE(reg.getNeighboursFrozen());
    const Eigen::Matrix4d T = reg.getFinalTransformation();
    EXPECT_LT((T.topRightCorner<3, 1>() - cyclic.T_gt.topRightCorner<3, 1>()).norm(),
              0.02);
    ASSERT_TRUE(reg.computeGradients());
    EXPECT_LE(reg.getGradientStepNorm(), pcl_wgicp::core::kMaxFixedPointStep);
    EXPECT_TRUE(allFinite(reg));
    // A second align from the same guess reaches the same frozen optimum.
    WGICP again;
    configure(again, cyclic, 1);
    again.align(out);
    EXPECT_TRUE(again.getNeighboursFrozen());
    EXPECT_EQ(again.getFinalTransformation(), reg.getFinalTransformation());
    // Soft correspondences on the same scene are smooth and do converge.
    WGICP soft;
    configure(soft, cyclic, 4);
    soft.align(out);
    EXPECT_TRUE(soft.hasConverged());
    EXPECT_TRUE(soft.computeGradients());
  }
  {
    // Converged by the loose PCL criteria, but far from the fixed point.
    WGICP reg;
    configure(reg, p, 1, 0.05);
    Cloud out;
    reg.align(out);
    ASSERT_TRUE(reg.hasConverged());
    EXPECT_FALSE(reg.computeGradients());
    EXPECT_GT(reg.getGradientStepNorm(), pcl_wgicp::core::kMaxFixedPointStep);
    EXPECT_TRUE(allFinite(reg));
    EXPECT_FALSE(reg.backpropagate(Eigen::Matrix4d::Ones()).valid);
  }
  {
    // A converged, valid alignment, then a non-finite loss gradient.
    WGICP reg;
    configure(reg, p, 1);
    Cloud out;
    reg.align(out);
    ASSERT_TRUE(reg.hasConverged());
    Eigen::Matrix4d bad = Eigen::Matrix4d::Zero();
    bad(0, 3) = std::numeric_limits<double>::quiet_NaN();
    const WGICP::WeightGradients g = reg.backpropagate(bad);
    EXPECT_FALSE(g.valid);
    EXPECT_TRUE(g.source.allFinite() && g.target.allFinite());
    // And a new source cloud after align invalidates the gradient.
    reg.setInputSource(p.target);
    EXPECT_FALSE(reg.computeGradients());
  }
  {
    // Collinear clouds: the rotation about the line is unobservable.
    Cloud::Ptr line_src(new Cloud), line_tgt(new Cloud);
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-3.0f, 3.0f);
    for (int k = 0; k < 200; ++k) {
      line_src->push_back(PointT(u(rng), 0.5f, 0.2f));
      line_tgt->push_back(PointT(u(rng), 0.5f, 0.2f));
    }
    WGICP reg;
    reg.setInputSource(line_src);
    reg.setInputTarget(line_tgt);
    reg.setSoftCorrespondences(3);
    reg.setTransformationEpsilon(1e-12);
    reg.setRotationEpsilon(1e-12);
    Cloud out;
    reg.align(out);
    EXPECT_FALSE(reg.computeGradients());
    EXPECT_TRUE(allFinite(reg));
    const WGICP::WeightGradients g = reg.backpropagate(Eigen::Matrix4d::Ones());
    EXPECT_FALSE(g.valid);
    EXPECT_TRUE(g.source.allFinite() && g.target.allFinite());
  }
}

// Scalar = float works too, and agrees with double to float accuracy.
TEST(WGICP, GradientsWithFloatScalar)
{
  const Pair p = makePair(300);
  WGICP reg;
  WGICPf regf;
  configure(reg, p, 4);
  configure(regf, p, 4);
  Cloud out;
  reg.align(out);
  regf.align(out);
  ASSERT_TRUE(reg.hasConverged());
  ASSERT_TRUE(regf.hasConverged());
  ASSERT_TRUE(reg.computeGradients());
  ASSERT_TRUE(regf.computeGradients()) << "step " << regf.getGradientStepNorm();
  const Eigen::MatrixXd& J = reg.getPoseJacobianSourceWeights();
  EXPECT_LE((regf.getPoseJacobianSourceWeights() - J).norm(), 1e-4 * J.norm());
}

} // namespace test_wgicp_gradients
