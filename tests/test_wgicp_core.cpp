// The PCL-free core of the registration: SE(3), covariances, kd-tree, factor, LM
// solver.
#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/core/kdtree.h>
#include <pcl_wgicp/core/lm_solver.h>
#include <pcl_wgicp/core/parallel_reduce.h>
#include <pcl_wgicp/core/se3.h>
#include <pcl_wgicp/core/wgicp_factor.h>

#include <Eigen/SVD>
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <utility>

// This file's own namespace: the unity build compiles several test files together.
namespace test_wgicp_core
{

using namespace pcl_wgicp::core;

namespace
{

KdTree::Points
randomPlanes(unsigned seed, int n)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-5.0f, 5.0f);
  std::normal_distribution<float> noise(0.0f, 0.005f);
  KdTree::Points pts;
  for (int i = 0; i < n; ++i) {
    switch (i % 3) {
    case 0:
      pts.emplace_back(u(rng), u(rng), noise(rng));
      break;
    case 1:
      pts.emplace_back(5.0f + noise(rng), u(rng), u(rng));
      break;
    default:
      pts.emplace_back(u(rng), 5.0f + noise(rng), u(rng));
      break;
    }
  }
  return pts;
}

Eigen::Matrix4d
pose(double yaw, double pitch, double roll, const Eigen::Vector3d& t)
{
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())
                             * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY())
                             * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  T.topRightCorner<3, 1>() = t;
  return T;
}

struct Problem {
  KdTree::Points source, target;
  Matrix3dVector source_cov, target_cov;
  std::vector<double> source_w, target_w;
  std::vector<int> active;
  KdTree target_tree;

  FactorInput input() const
  {
    return {
      &source, &source_cov, &source_w, &active, &target, &target_cov, &target_w
    };
  }
};

/** Source = `world` seen from T_true^-1 (another sample of the target's
 * surfaces), with covariances, unit weights and every source point active. */
void
makeProblem(Problem& p,
            const Eigen::Matrix4d& T_true,
            KdTree::Points target,
            const KdTree::Points& world)
{
  p.target = std::move(target);
  const Eigen::Matrix4d inv = T_true.inverse();
  for (const auto& q : world)
    p.source.push_back(
        (inv.topLeftCorner<3, 3>() * q.cast<double>() + inv.topRightCorner<3, 1>())
            .cast<float>());
  KdTree source_tree;
  source_tree.build(p.source);
  p.target_tree.build(p.target);
  ASSERT_TRUE(computeCovariances(source_tree, p.source, 20, 1e-3, 2, p.source_cov));
  ASSERT_TRUE(computeCovariances(p.target_tree, p.target, 20, 1e-3, 2, p.target_cov));
  p.source_w.assign(p.source.size(), 1.0);
  p.target_w.assign(p.target.size(), 1.0);
  for (std::size_t i = 0; i < p.source.size(); ++i)
    p.active.push_back(static_cast<int>(i));
}

} // namespace

TEST(WGICPCore, Se3ExpLogRoundTrip)
{
  Vector6d xi;
  xi << 0.3, -0.2, 0.1, 1.0, -2.0, 0.5;
  const Eigen::Matrix4d T = expSE3(xi);
  EXPECT_LT((logSE3(T) - xi).norm(), 1e-12);
  EXPECT_LT((T.topLeftCorner<3, 3>().transpose() * T.topLeftCorner<3, 3>()
             - Eigen::Matrix3d::Identity())
                .norm(),
            1e-12);
  const Eigen::Vector3d a(1, 2, 3), b(-1, 0.5, 2);
  EXPECT_LT((skew(a) * b - a.cross(b)).norm(), 1e-15);
  // Small angles go through the Taylor branch and stay accurate.
  const Eigen::Vector3d tiny(1e-8, -2e-8, 3e-8);
  EXPECT_LT((expSO3(tiny)
             - Eigen::AngleAxisd(tiny.norm(), tiny.normalized()).toRotationMatrix())
                .norm(),
            1e-15);
  EXPECT_NEAR(rotationAngle(expSO3(Eigen::Vector3d(0, 0, 0.7))), 0.7, 1e-12);
}

TEST(WGICPCore, RegularisedCovarianceMatchesPclSvdConstruction)
{
  const KdTree::Points pts = randomPlanes(3, 300);
  std::vector<int> idx(20);
  std::iota(idx.begin(), idx.end(), 0);
  for (int k = 0; k < 20; ++k)
    idx[k] = 3 * k; // points of one plane (z ~ 0)
  const Eigen::Matrix3d C = sampleCovariance(pts, idx.data(), 20);
  // pcl::GICP: U diag(1, 1, eps) U^T from the SVD of C.
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(C, Eigen::ComputeFullU);
  Eigen::Matrix3d expected = Eigen::Matrix3d::Zero();
  for (int k = 0; k < 3; ++k)
    expected += (k == 2 ? 1e-3 : 1.0) * svd.matrixU().col(k)
                * svd.matrixU().col(k).transpose();
  const NeighbourhoodEigen e = decomposeCovariance(C);
  EXPECT_LT((regularizedCovariance(e.normal, 1e-3) - expected).cwiseAbs().maxCoeff(),
            1e-9);
  EXPECT_GT(std::abs(e.normal.z()), 0.99); // the plane's normal
  EXPECT_LE(e.eigenvalues(0), e.eigenvalues(1));
  EXPECT_LE(e.eigenvalues(1), e.eigenvalues(2));
}

TEST(WGICPCore, KdTreeAgreesWithBruteForce)
{
  KdTree::Points pts = randomPlanes(4, 2000);
  pts[7]
      = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()); // skipped
  KdTree tree;
  tree.build(pts);
  EXPECT_EQ(tree.size(), pts.size() - 1);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-6.0f, 6.0f);
  for (int q = 0; q < 200; ++q) {
    const Eigen::Vector3f query(u(rng), u(rng), u(rng));
    std::vector<std::pair<float, int>> all;
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (pts[i].allFinite())
        all.emplace_back((pts[i] - query).squaredNorm(), static_cast<int>(i));
    std::sort(all.begin(), all.end());
    int idx[20];
    float sq[20];
    ASSERT_EQ(tree.knn(query, 20, idx, sq), 20);
    for (int k = 0; k < 20; ++k) {
      EXPECT_FLOAT_EQ(sq[k], all[k].first);
      EXPECT_NE(idx[k], 7);
    }
    int nn;
    float d;
    const bool found = tree.nearest(query, 1.0f, nn, d);
    EXPECT_EQ(found, all[0].first < 1.0f);
    if (found) {
      EXPECT_FLOAT_EQ(d, all[0].first);
    }
  }
}

TEST(WGICPCore, DeterministicReduceIsIndependentOfThreads)
{
  std::vector<double> v(100000);
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (auto& x : v)
    x = u(rng) * 1e6;
  auto sum = [&](int threads) {
    return deterministicReduce(
        static_cast<int>(v.size()), threads, 0.0, [&](int b, int e, double& acc) {
          for (int i = b; i < e; ++i)
            acc += v[i];
        });
  };
  const double s1 = sum(1);
  EXPECT_EQ(s1, sum(2));
  EXPECT_EQ(s1, sum(3));
}

TEST(WGICPCore, FactorGradientAndHessianMatchFiniteDifferences)
{
  for (int kd : { 1, 4 }) {
    Problem p;
    makeProblem(p,
                pose(0.05, 0.01, -0.02, Eigen::Vector3d(0.2, -0.1, 0.05)),
                randomPlanes(1, 1500),
                randomPlanes(2, 1500));
    FactorSettings settings;
    settings.num_neighbours = kd;
    settings.threads = 2;
    WgicpFactor factor(p.input(), kdTreeSearch(p.target_tree), settings);
    const Eigen::Matrix4d T = pose(0.04, 0.0, -0.01, Eigen::Vector3d(0.15, -0.05, 0.0));
    const LinearSystem sys = factor.linearize(T);
    ASSERT_GT(sys.num_pairs, 1000);
    EXPECT_NEAR(factor.evaluate(T), sys.cost, 1e-9 * sys.cost);
    // With the cached pairs, E(Exp(xi) T) = E + 2 g^T xi + xi^T H xi + O(xi^3).
    const double h = 1e-5;
    for (int k = 0; k < 6; ++k) {
      Vector6d xi = Vector6d::Zero();
      xi[k] = h;
      const double ep = factor.evaluate(expSE3(xi) * T),
                   em = factor.evaluate(expSE3(-xi) * T);
      EXPECT_NEAR((ep - em) / (2 * h),
                  2 * sys.g[k],
                  1e-5 * std::max(1.0, std::abs(2 * sys.g[k])))
          << "kd " << kd << " component " << k;
      // d is linear in the translation part, so there H is the exact half-Hessian
      // (in rotation it is the Gauss-Newton approximation).
      if (k >= 3) {
        EXPECT_NEAR((ep - 2 * sys.cost + em) / (h * h),
                    2 * sys.H(k, k),
                    1e-3 * std::abs(2 * sys.H(k, k)));
      }
    }
    EXPECT_LT((sys.H - sys.H.transpose()).cwiseAbs().maxCoeff(),
              1e-9 * sys.H.cwiseAbs().maxCoeff());
    // Soft weights are a softmax: each source's omegas sum to one.
    if (kd > 1) {
      for (std::size_t s = 0; s < p.active.size(); s += 97) {
        double sum = 0.0;
        for (int m = 0; m < kd; ++m)
          if (factor.pairs()[s * kd + m].target >= 0)
            sum += factor.pairs()[s * kd + m].omega;
        EXPECT_NEAR(sum, 1.0, 1e-12);
      }
    }
  }
}

TEST(WGICPCore, LevenbergMarquardtRecoversAKnownTransform)
{
  const Eigen::Matrix4d T_true
      = pose(0.08, -0.02, 0.03, Eigen::Vector3d(0.4, -0.3, 0.1));
  Problem p;
  makeProblem(p, T_true, randomPlanes(1, 1500), randomPlanes(2, 1500));
  WgicpFactor factor(p.input(), kdTreeSearch(p.target_tree), FactorSettings());
  LmSettings lm;
  lm.rotation_epsilon = 1e-7;
  lm.translation_epsilon = 1e-7;
  const LmResult r = solveLevenbergMarquardt(factor, Eigen::Matrix4d::Identity(), lm);
  EXPECT_EQ(r.status, LmStatus::converged);
  EXPECT_LT(
      (r.transformation.topRightCorner<3, 1>() - T_true.topRightCorner<3, 1>()).norm(),
      2e-3);
  EXPECT_LT(rotationAngle(r.transformation.topLeftCorner<3, 3>().transpose()
                          * T_true.topLeftCorner<3, 3>()),
            2e-4);
  // Iteration limit without convergence is reported as such.
  LmSettings one = lm;
  one.max_iterations = 1;
  EXPECT_EQ(solveLevenbergMarquardt(factor, Eigen::Matrix4d::Identity(), one).status,
            LmStatus::max_iterations);
}

namespace
{

/** Ground, two walls and a slanted plane, 5 mm noise (the cycling scene of
 * the reliability issue: 300 source / 400 target points). */
KdTree::Points
groundWallsSlant(unsigned seed, int n)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  KdTree::Points pts;
  for (int i = 0; i < n; ++i) {
    const float a = u(rng), b = u(rng), which = u(rng);
    if (which < 0.4f) {
      pts.emplace_back(-4.0f + 8.0f * a, -4.0f + 8.0f * b, noise(rng));
    } else if (which < 0.6f) {
      pts.emplace_back(4.0f + noise(rng), -4.0f + 8.0f * a, 3.0f * b);
    } else if (which < 0.8f) {
      pts.emplace_back(-4.0f + 8.0f * a, 4.0f + noise(rng), 3.0f * b);
    } else {
      const float x = -3.0f + 3.0f * a, y = -3.0f + 3.0f * b;
      pts.emplace_back(x, y, 0.5f + 0.4f * x + 0.3f * y + noise(rng));
    }
  }
  return pts;
}

} // namespace

// Hard correspondences (k_d = 1) at tight tolerances: the neighbour sets cycle
// and plain LM runs into its iteration limit; with the cycle freeze it
// converges on the frozen sets, to a stationary point of that set.
TEST(WGICPCore, CyclingCorrespondencesAreFrozenAndConverge)
{
  const unsigned seed = 5;
  std::mt19937 rng(seed * 7919);
  std::uniform_real_distribution<double> m(-1.0, 1.0);
  Vector6d xi;
  xi << 0.03 * m(rng), 0.03 * m(rng), 0.08 * m(rng), 0.4 * m(rng), 0.4 * m(rng),
      0.05 * m(rng);
  const Eigen::Matrix4d T_true = leftPerturb(xi, Eigen::Matrix4d::Identity());
  Problem p;
  makeProblem(
      p, T_true, groundWallsSlant(2 * seed, 400), groundWallsSlant(2 * seed + 1, 300));
  FactorSettings fs;
  fs.num_neighbours = 1;
  fs.max_sq_distance = 4.0; // 2 m
  LmSettings lm;
  lm.rotation_epsilon = 1e-11;
  lm.translation_epsilon = 1e-11;
  lm.max_iterations = 200;

  lm.freeze_on_cycle = false;
  WgicpFactor plain(p.input(), kdTreeSearch(p.target_tree), fs);
  const LmResult cycling
      = solveLevenbergMarquardt(plain, Eigen::Matrix4d::Identity(), lm);
  EXPECT_EQ(cycling.status, LmStatus::max_iterations);
  EXPECT_FALSE(cycling.neighbours_frozen);

  lm.freeze_on_cycle = true;
  WgicpFactor factor(p.input(), kdTreeSearch(p.target_tree), fs);
  const LmResult r = solveLevenbergMarquardt(factor, Eigen::Matrix4d::Identity(), lm);
  ASSERT_EQ(r.status, LmStatus::converged);
  EXPECT_TRUE(r.neighbours_frozen);
  EXPECT_GT(r.frozen_at, 2);
  EXPECT_LT(r.iterations, lm.max_iterations);
  EXPECT_TRUE(factor.neighboursFrozen());
  EXPECT_LT(
      (r.transformation.topRightCorner<3, 1>() - T_true.topRightCorner<3, 1>()).norm(),
      0.02);
  // Stationary on the frozen set: its Gauss-Newton step at the result is tiny.
  const LinearSystem at = factor.linearize(r.transformation);
  const Vector6d step = at.H.ldlt().solve(-at.g);
  EXPECT_LT(step.norm(), 1e-8);
  // The frozen sets are the ones linearize() keeps using.
  std::vector<int> frozen_targets;
  for (const FactorPair& pair : factor.pairs())
    frozen_targets.push_back(pair.target);
  EXPECT_EQ(frozen_targets, factor.frozenNeighbours());
}

} // namespace test_wgicp_core
