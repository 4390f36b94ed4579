// core::ImplicitPoseGradient and core/training_losses.h against finite
// differences of the re-converged pose, of the fixed-point map g and of an
// unrolled solver, on synthetic room scenes (double precision throughout).
#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/core/implicit_gradient.h>
#include <pcl_wgicp/core/kdtree.h>
#include <pcl_wgicp/core/lm_solver.h>
#include <pcl_wgicp/core/se3.h>
#include <pcl_wgicp/core/training_losses.h>
#include <pcl_wgicp/core/wgicp_factor.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_implicit_gradient
{

using namespace pcl_wgicp::core;

namespace
{

// Central-difference steps: 1e-4 for weights (dimensionless), 2^-15 m for
// point coordinates. The scenes are quantised to 2^-20 m, so a +- 2^-15 is
// exact in float for |a| < 8 m: the perturbed coordinates move by exactly h.
constexpr double kWeightStep = 1e-4;
constexpr double kPointStep = 1.0 / 32768.0;
constexpr int kPoints = 200; // per cloud

/** Rounds to a multiple of 2^-20 m so that a +- kPointStep is exact in float for |a| <
 * 8 m. */
Eigen::Vector3f
quantise(const Eigen::Vector3d& p)
{
  const double q = 1048576.0;
  return ((p * q).array().round() / q).matrix().cast<float>();
}

/** A point on a floor, two walls, a box and a slanted panel, in metres. */
Eigen::Vector3d
roomPoint(std::mt19937& rng)
{
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double a = u(rng), b = u(rng), which = u(rng);
  if (which < 0.35)
    return { -3.0 + 6.0 * a, -3.0 + 6.0 * b, 0.0 }; // floor
  if (which < 0.55)
    return { 3.0, -3.0 + 6.0 * a, 2.5 * b }; // wall x = 3
  if (which < 0.75)
    return { -3.0 + 6.0 * a, 3.0, 2.5 * b }; // wall y = 3
  if (which < 0.9) {                         // box top and side
    if (a < 0.5)
      return { -1.5 + 2.0 * a * 1.0 / 0.5, -1.5 + 1.0 * b, 1.0 };
    return { -1.5 + 1.0 * b, -1.5, 2.0 * (a - 0.5) };
  }
  return { -2.5 + 1.5 * a, 1.0 + 1.0 * b, 0.4 + 0.5 * a + 0.3 * b }; // slanted panel
}

struct Scene {
  KdTree::Points source, target;
  Matrix3dVector source_cov, target_cov;
  std::vector<double> wa, wb;
  std::vector<int> active;
  std::unique_ptr<KdTree> target_tree;
  Eigen::Matrix4d T_gt = Eigen::Matrix4d::Identity();
  FactorSettings settings;

  FactorInput input(const KdTree::Points* src = nullptr,
                    const std::vector<double>* wa_override = nullptr,
                    const std::vector<double>* wb_override = nullptr) const
  {
    FactorInput in;
    in.source_points = src ? src : &source;
    in.source_covariances = &source_cov;
    in.source_weights = wa_override ? wa_override : &wa;
    in.active_source = &active;
    in.target_points = &target;
    in.target_covariances = &target_cov;
    in.target_weights = wb_override ? wb_override : &wb;
    return in;
  }
};

/** n source and m target points sampled independently from the same room,
 * the source seen from T_gt^-1; every 23rd source point is left inactive. */
std::unique_ptr<Scene>
makeScene(int n, int m, int k_d, double tau, unsigned seed = 7)
{
  auto scene = std::make_unique<Scene>();
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.005);
  std::uniform_real_distribution<double> weight(0.4, 1.0);
  scene->T_gt
      = leftPerturb((Vector6d() << 0.02, -0.03, 0.05, 0.15, -0.1, 0.05).finished(),
                    Eigen::Matrix4d::Identity());
  const Eigen::Matrix4d inv = scene->T_gt.inverse();
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d w
        = roomPoint(rng) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    scene->source.push_back(
        quantise(inv.topLeftCorner<3, 3>() * w + inv.topRightCorner<3, 1>()));
    scene->wa.push_back(weight(rng));
    if (i % 23 != 5)
      scene->active.push_back(i);
  }
  for (int j = 0; j < m; ++j) {
    Eigen::Vector3d w
        = roomPoint(rng) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    scene->target.push_back(quantise(w));
    scene->wb.push_back(weight(rng));
  }
  KdTree source_tree;
  source_tree.build(scene->source);
  scene->target_tree = std::make_unique<KdTree>();
  scene->target_tree->build(scene->target);
  computeCovariances(source_tree, scene->source, 20, 1e-3, 1, scene->source_cov);
  computeCovariances(
      *scene->target_tree, scene->target, 20, 1e-3, 1, scene->target_cov);
  scene->settings.num_neighbours = k_d;
  scene->settings.tau = tau;
  scene->settings.max_sq_distance = 4.0;
  scene->settings.threads = 1;
  return scene;
}

std::vector<int>
targetsOf(const std::vector<FactorPair>& pairs)
{
  std::vector<int> out;
  out.reserve(pairs.size());
  for (const FactorPair& p : pairs)
    out.push_back(p.target);
  return out;
}

/** The converged fixed point: LM, then alternate neighbour searches and
 * frozen Newton refinements until the neighbour sets found at the refined
 * pose are the ones it was refined with. */
struct FixedPoint {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  std::vector<FactorPair> pairs;
};

FixedPoint
converge(const Scene& scene, const FactorInput& in)
{
  WgicpFactor factor(in, kdTreeSearch(*scene.target_tree), scene.settings);
  LmSettings lm;
  lm.rotation_epsilon = 1e-10;
  lm.translation_epsilon = 1e-10;
  lm.max_iterations = 100;
  // With hard correspondences LM may end in a 2-cycle of neighbour sets at
  // this tight epsilon; the loop below settles it either way.
  const LmResult result
      = solveLevenbergMarquardt(factor, Eigen::Matrix4d::Identity(), lm);
  EXPECT_NE(result.status, LmStatus::numerical_failure);
  FixedPoint fp;
  fp.T = result.transformation;
  for (int round = 0; round < 10; ++round) {
    factor.linearize(fp.T);
    fp.pairs = factor.pairs();
    EXPECT_TRUE(refineFixedPoint(in, fp.pairs, scene.settings, fp.T, 1e-13, 30));
    factor.linearize(fp.T);
    if (targetsOf(factor.pairs()) == targetsOf(fp.pairs))
      return fp;
  }
  ADD_FAILURE() << "neighbour sets did not settle";
  return fp;
}

/** Re-converge with the neighbour sets of `frozen` after a parameter change,
 * warm-started at T, to a Newton step below 1e-12; asserts that a fresh
 * neighbour search at the result finds the same sets (so the result is a
 * fixed point of the real algorithm). */
Eigen::Matrix4d
resolveFrozen(const Scene& scene,
              const FactorInput& in,
              const FixedPoint& frozen,
              const char* what = "",
              int index = -1)
{
  Eigen::Matrix4d T = frozen.T;
  double step = 0.0;
  EXPECT_TRUE(refineFixedPoint(in, frozen.pairs, scene.settings, T, 1e-12, 30, &step))
      << "step " << step;
  WgicpFactor check(in, kdTreeSearch(*scene.target_tree), scene.settings);
  check.linearize(T);
  EXPECT_EQ(targetsOf(check.pairs()), targetsOf(frozen.pairs))
      << "the neighbour sets changed between finite-difference solves (" << what << " "
      << index << ")";
  return T;
}

/** xi with T = Exp(xi) T0 (decoupled exponential, se3.h). */
Vector6d
leftDifference(const Eigen::Matrix4d& T, const Eigen::Matrix4d& T0)
{
  return logSE3(T * T0.inverse());
}

/** max over columns of |a_k - f_k| / max(|f_k|, floor * max_k |f_k|). */
double
maxColumnRelativeError(const Eigen::MatrixXd& a,
                       const Eigen::MatrixXd& f,
                       double floor = 1e-3)
{
  double fmax = 0.0;
  for (Eigen::Index k = 0; k < f.cols(); ++k)
    fmax = std::max(fmax, f.col(k).norm());
  double worst = 0.0;
  for (Eigen::Index k = 0; k < f.cols(); ++k)
    worst = std::max(
        worst, (a.col(k) - f.col(k)).norm() / std::max(f.col(k).norm(), floor * fmax));
  return worst;
}

/** Finite differences of the re-converged pose, every source weight, target
 * weight and source coordinate of the active/matched points (others must be
 * zero columns in the analytic Jacobian). */
struct FdJacobians {
  Eigen::MatrixXd source_weights, target_weights, source_points;
};

FdJacobians
finiteDifferencePose(const Scene& scene, const FixedPoint& fp)
{
  const int n = static_cast<int>(scene.source.size());
  const int m = static_cast<int>(scene.target.size());
  FdJacobians fd;
  fd.source_weights = Eigen::MatrixXd::Zero(6, n);
  fd.target_weights = Eigen::MatrixXd::Zero(6, m);
  fd.source_points = Eigen::MatrixXd::Zero(6, 3 * n);
  const Matrix3dVector cov_src = scene.source_cov, cov_tgt = scene.target_cov;

  for (int i : scene.active) {
    std::vector<double> w = scene.wa;
    w[i] = scene.wa[i] + kWeightStep;
    const Eigen::Matrix4d Tp
        = resolveFrozen(scene, scene.input(nullptr, &w), fp, "w^A", i);
    w[i] = scene.wa[i] - kWeightStep;
    const Eigen::Matrix4d Tm
        = resolveFrozen(scene, scene.input(nullptr, &w), fp, "w^A", i);
    fd.source_weights.col(i)
        = (leftDifference(Tp, fp.T) - leftDifference(Tm, fp.T)) / (2.0 * kWeightStep);
  }
  std::vector<char> matched(m, 0);
  for (const FactorPair& p : fp.pairs)
    if (p.target >= 0)
      matched[p.target] = 1;
  for (int j = 0; j < m; ++j) {
    if (!matched[j])
      continue;
    std::vector<double> w = scene.wb;
    w[j] = scene.wb[j] + kWeightStep;
    const Eigen::Matrix4d Tp
        = resolveFrozen(scene, scene.input(nullptr, nullptr, &w), fp, "w^B", j);
    w[j] = scene.wb[j] - kWeightStep;
    const Eigen::Matrix4d Tm
        = resolveFrozen(scene, scene.input(nullptr, nullptr, &w), fp, "w^B", j);
    fd.target_weights.col(j)
        = (leftDifference(Tp, fp.T) - leftDifference(Tm, fp.T)) / (2.0 * kWeightStep);
  }
  for (int i : scene.active) {
    for (int c = 0; c < 3; ++c) {
      KdTree::Points pts = scene.source;
      pts[i][c] = static_cast<float>(scene.source[i][c] + kPointStep);
      const double hp = static_cast<double>(pts[i][c]) - scene.source[i][c];
      const Eigen::Matrix4d Tp
          = resolveFrozen(scene, scene.input(&pts), fp, "a", 3 * i + c);
      pts[i][c] = static_cast<float>(scene.source[i][c] - kPointStep);
      const double hm = static_cast<double>(pts[i][c]) - scene.source[i][c];
      const Eigen::Matrix4d Tm
          = resolveFrozen(scene, scene.input(&pts), fp, "a", 3 * i + c);
      EXPECT_EQ(hp, kPointStep);
      EXPECT_EQ(hm, -kPointStep);
      fd.source_points.col(3 * i + c)
          = (leftDifference(Tp, fp.T) - leftDifference(Tm, fp.T)) / (hp - hm);
    }
  }
  // The covariances are held fixed: the harness must not have touched them.
  for (std::size_t k = 0; k < cov_src.size(); ++k)
    EXPECT_TRUE(cov_src[k] == scene.source_cov[k]);
  for (std::size_t k = 0; k < cov_tgt.size(); ++k)
    EXPECT_TRUE(cov_tgt[k] == scene.target_cov[k]);
  return fd;
}

/** The fixed-point map g at Exp(xi) T with frozen pairs. */
Vector6d
gAt(const Scene& scene,
    const FixedPoint& fp,
    const Eigen::Matrix4d& T,
    const Vector6d& xi)
{
  return linearizeFixedPoint(scene.input(), fp.pairs, scene.settings, expSE3(xi) * T).g;
}

/** Central differences of g with respect to the left perturbation. */
Matrix6d
finiteDifferenceA(const Scene& scene,
                  const FixedPoint& fp,
                  const Eigen::Matrix4d& T,
                  double h)
{
  Matrix6d A;
  for (int k = 0; k < 6; ++k) {
    Vector6d e = Vector6d::Zero();
    e[k] = h;
    A.col(k) = (gAt(scene, fp, T, e) - gAt(scene, fp, T, -e)) / (2.0 * h);
  }
  return A;
}

struct Case {
  int k_d;
  double tau;
};

class ImplicitGradientCase : public ::testing::TestWithParam<Case>
{
};

} // namespace

// The re-evaluated fixed-point map equals the library's linearisation at T*.
TEST_P(ImplicitGradientCase, FixedPointMapMatchesFactor)
{
  const auto scene = makeScene(kPoints, kPoints, GetParam().k_d, GetParam().tau);
  const FixedPoint fp = converge(*scene, scene->input());
  WgicpFactor factor(
      scene->input(), kdTreeSearch(*scene->target_tree), scene->settings);
  const LinearSystem sys = factor.linearize(fp.T);
  const FixedPointSystem ours
      = linearizeFixedPoint(scene->input(), factor.pairs(), scene->settings, fp.T);
  EXPECT_LE((ours.H - sys.H).norm(), 1e-12 * sys.H.norm());
  EXPECT_LE((ours.g - sys.g).norm(), 1e-12 * sys.H.norm());
  EXPECT_EQ(ours.num_pairs, sys.num_pairs);
  // And T* is a fixed point: g vanishes to round-off.
  EXPECT_LE(sys.g.norm(), 1e-10 * sys.H.norm());
}

// A = dg/dxi against central differences of g, at T* and away from it.
TEST_P(ImplicitGradientCase, FixedPointJacobianMatchesFiniteDifferences)
{
  const auto scene = makeScene(kPoints, kPoints, GetParam().k_d, GetParam().tau);
  const FixedPoint fp = converge(*scene, scene->input());
  const Eigen::Matrix4d away = leftPerturb(
      (Vector6d() << 0.004, -0.003, 0.002, 0.01, 0.02, -0.01).finished(), fp.T);
  for (const Eigen::Matrix4d& T : { fp.T, away }) {
    const Matrix6d A
        = linearizeFixedPoint(scene->input(), fp.pairs, scene->settings, T).A;
    // Richardson extrapolation of central differences: O(h^4) truncation.
    const double h = 1e-4;
    const Matrix6d fd = (4.0 * finiteDifferenceA(*scene, fp, T, h / 2)
                         - finiteDifferenceA(*scene, fp, T, h))
                        / 3.0;
    EXPECT_LE(maxColumnRelativeError(A, fd, 0.0), 1e-8);
    // Not symmetric: the extra terms are not small.
    EXPECT_GT((A - A.transpose()).norm(), 1e-4 * A.norm());
  }
}

// The implicit pose Jacobians against finite differences of the re-converged pose.
TEST_P(ImplicitGradientCase, PoseJacobiansMatchFiniteDifferences)
{
  const auto scene = makeScene(kPoints, kPoints, GetParam().k_d, GetParam().tau);
  const FixedPoint fp = converge(*scene, scene->input());
  const ImplicitPoseGradient grad(scene->input(), fp.pairs, scene->settings, fp.T);
  ASSERT_TRUE(grad.valid()) << toString(grad.status()) << " rcond "
                            << grad.reciprocalCondition() << " step "
                            << grad.fixedPointStep();
  const FdJacobians fd = finiteDifferencePose(*scene, fp);
  const Eigen::MatrixXd Jwa = grad.poseJacobianSourceWeights();
  const Eigen::MatrixXd Jwb = grad.poseJacobianTargetWeights();
  const Eigen::MatrixXd Ja = grad.poseJacobianSourcePoints();
  ASSERT_EQ(Jwa.cols(), kPoints);
  ASSERT_EQ(Jwb.cols(), kPoints);
  ASSERT_EQ(Ja.cols(), 3 * kPoints);
  EXPECT_LE(maxColumnRelativeError(Jwa, fd.source_weights), 1e-4);
  EXPECT_LE(maxColumnRelativeError(Jwb, fd.target_weights), 1e-4);
  EXPECT_LE(maxColumnRelativeError(Ja, fd.source_points), 1e-4);
  // Inactive source points have zero columns.
  for (int i = 5; i < kPoints; i += 23) {
    EXPECT_EQ(Jwa.col(i).norm(), 0.0);
    EXPECT_EQ(Ja.middleCols<3>(3 * i).norm(), 0.0);
  }
  // The Gauss-Newton H alone is not the fixed-point Jacobian.
  ImplicitGradientSettings gn;
  gn.exact = false;
  const ImplicitPoseGradient gauss_newton(
      scene->input(), fp.pairs, scene->settings, fp.T, gn);
  ASSERT_TRUE(gauss_newton.valid());
  const double gn_error
      = std::max({ maxColumnRelativeError(gauss_newton.poseJacobianSourceWeights(),
                                          fd.source_weights),
                   maxColumnRelativeError(gauss_newton.poseJacobianTargetWeights(),
                                          fd.target_weights),
                   maxColumnRelativeError(gauss_newton.poseJacobianSourcePoints(),
                                          fd.source_points) });
  RecordProperty("gauss_newton_relative_error", std::to_string(gn_error));
  std::printf("exact A: max column errors %.2e %.2e %.2e; Gauss-Newton H: %.2e\n",
              maxColumnRelativeError(Jwa, fd.source_weights),
              maxColumnRelativeError(Jwb, fd.target_weights),
              maxColumnRelativeError(Ja, fd.source_points),
              gn_error);
  if (GetParam().k_d > 1)
    EXPECT_GT(gn_error, 1e-2) << "the soft-correspondence terms of A should matter";
  else
    EXPECT_GT(gn_error, 1e-4);
}

// The VJP equals J^T dL/dxi, and finite differences of a pose loss.
TEST_P(ImplicitGradientCase, VectorJacobianProduct)
{
  const auto scene = makeScene(kPoints, kPoints, GetParam().k_d, GetParam().tau);
  const FixedPoint fp = converge(*scene, scene->input());
  const ImplicitPoseGradient grad(scene->input(), fp.pairs, scene->settings, fp.T);
  ASSERT_TRUE(grad.valid());
  const PoseLoss loss = frobeniusPoseLoss(fp.T, scene->T_gt);
  const Vector6d dL_dxi = leftPerturbationGradient(loss.gradient, fp.T);
  const ImplicitPoseGradient::Gradients vjp = grad.vectorJacobianProduct(dL_dxi);
  const Eigen::VectorXd ja = grad.poseJacobianSourceWeights().transpose() * dL_dxi;
  const Eigen::VectorXd jb = grad.poseJacobianTargetWeights().transpose() * dL_dxi;
  const Eigen::VectorXd jp = grad.poseJacobianSourcePoints().transpose() * dL_dxi;
  EXPECT_LE((vjp.source_weights - ja).norm(), 1e-10 * ja.norm());
  EXPECT_LE((vjp.target_weights - jb).norm(), 1e-10 * jb.norm());
  EXPECT_LE((vjp.source_points - jp).norm(), 1e-10 * jp.norm());

  // Finite differences of L(T*(theta)) for a sample of parameters.
  auto lossAt = [&](const FactorInput& in) {
    return frobeniusPoseLoss(resolveFrozen(*scene, in, fp), scene->T_gt).value;
  };
  double worst = 0.0;
  for (int k = 0; k < 10; ++k) {
    const int i = scene->active[(k * 37) % scene->active.size()];
    std::vector<double> w = scene->wa;
    w[i] += kWeightStep;
    const double lp = lossAt(scene->input(nullptr, &w));
    w[i] = scene->wa[i] - kWeightStep;
    const double lm = lossAt(scene->input(nullptr, &w));
    const double fd = (lp - lm) / (2.0 * kWeightStep);
    worst = std::max(worst, std::abs(vjp.source_weights[i] - fd) / std::abs(fd));

    const int j = fp.pairs[(k * 53) % fp.pairs.size()].target;
    if (j >= 0) {
      std::vector<double> v = scene->wb;
      v[j] += kWeightStep;
      const double lp2 = lossAt(scene->input(nullptr, nullptr, &v));
      v[j] = scene->wb[j] - kWeightStep;
      const double lm2 = lossAt(scene->input(nullptr, nullptr, &v));
      const double fd2 = (lp2 - lm2) / (2.0 * kWeightStep);
      worst = std::max(worst, std::abs(vjp.target_weights[j] - fd2) / std::abs(fd2));
    }
    KdTree::Points pts = scene->source;
    const int c = k % 3;
    pts[i][c] = static_cast<float>(scene->source[i][c] + kPointStep);
    const double lp3 = lossAt(scene->input(&pts));
    pts[i][c] = static_cast<float>(scene->source[i][c] - kPointStep);
    const double lm3 = lossAt(scene->input(&pts));
    const double fd3 = (lp3 - lm3) / (2.0 * kPointStep);
    worst
        = std::max(worst, std::abs(vjp.source_points[3 * i + c] - fd3) / std::abs(fd3));
  }
  EXPECT_LE(worst, 1e-5);
}

// An independent oracle: 20 undamped solver iterations (linearize with a fresh
// neighbour search each time, then the Gauss-Newton step, i.e. LM with
// lambda -> 0), differentiated by finite differences.
TEST_P(ImplicitGradientCase, AgreesWithUnrolledSolver)
{
  const auto scene = makeScene(kPoints, kPoints, GetParam().k_d, GetParam().tau);
  const FixedPoint fp = converge(*scene, scene->input());
  const ImplicitPoseGradient grad(scene->input(), fp.pairs, scene->settings, fp.T);
  ASSERT_TRUE(grad.valid());
  const Eigen::Matrix4d start = leftPerturb(
      (Vector6d() << 0.005, -0.004, 0.006, 0.02, -0.015, 0.01).finished(), fp.T);
  auto unrolled = [&](const FactorInput& in) {
    WgicpFactor factor(in, kdTreeSearch(*scene->target_tree), scene->settings);
    Eigen::Matrix4d T = start;
    for (int it = 0; it < 20; ++it) {
      const LinearSystem sys = factor.linearize(T);
      T = leftPerturb(sys.H.ldlt().solve(-sys.g), T);
    }
    factor.linearize(T);
    EXPECT_EQ(targetsOf(factor.pairs()), targetsOf(fp.pairs));
    return T;
  };
  const Eigen::MatrixXd Jwa = grad.poseJacobianSourceWeights();
  const Eigen::MatrixXd Jwb = grad.poseJacobianTargetWeights();
  const Eigen::MatrixXd Ja = grad.poseJacobianSourcePoints();
  Eigen::MatrixXd ours(6, 24), oracle(6, 24);
  for (int k = 0; k < 8; ++k) {
    const int i = scene->active[(k * 41 + 3) % scene->active.size()];
    std::vector<double> w = scene->wa;
    w[i] += kWeightStep;
    const Eigen::Matrix4d Tp = unrolled(scene->input(nullptr, &w));
    w[i] = scene->wa[i] - kWeightStep;
    const Eigen::Matrix4d Tm = unrolled(scene->input(nullptr, &w));
    oracle.col(k)
        = (leftDifference(Tp, fp.T) - leftDifference(Tm, fp.T)) / (2.0 * kWeightStep);
    ours.col(k) = Jwa.col(i);

    const int j = fp.pairs[(k * 59 + 1) % fp.pairs.size()].target;
    std::vector<double> v = scene->wb;
    const int jj = j >= 0 ? j : fp.pairs[0].target;
    v[jj] += kWeightStep;
    const Eigen::Matrix4d Tp2 = unrolled(scene->input(nullptr, nullptr, &v));
    v[jj] = scene->wb[jj] - kWeightStep;
    const Eigen::Matrix4d Tm2 = unrolled(scene->input(nullptr, nullptr, &v));
    oracle.col(8 + k)
        = (leftDifference(Tp2, fp.T) - leftDifference(Tm2, fp.T)) / (2.0 * kWeightStep);
    ours.col(8 + k) = Jwb.col(jj);

    KdTree::Points pts = scene->source;
    const int c = k % 3;
    pts[i][c] = static_cast<float>(scene->source[i][c] + kPointStep);
    const Eigen::Matrix4d Tp3 = unrolled(scene->input(&pts));
    pts[i][c] = static_cast<float>(scene->source[i][c] - kPointStep);
    const Eigen::Matrix4d Tm3 = unrolled(scene->input(&pts));
    oracle.col(16 + k)
        = (leftDifference(Tp3, fp.T) - leftDifference(Tm3, fp.T)) / (2.0 * kPointStep);
    ours.col(16 + k) = Ja.col(3 * i + c);
  }
  EXPECT_LE(maxColumnRelativeError(ours, oracle, 0.0), 1e-5);
}

// Results do not depend on the thread count (bit-identical).
TEST_P(ImplicitGradientCase, DeterministicAcrossThreads)
{
  const auto scene = makeScene(700, 700, GetParam().k_d, GetParam().tau);
  const FixedPoint fp = converge(*scene, scene->input());
  FactorSettings two = scene->settings;
  two.threads = 2;
  const ImplicitPoseGradient g1(scene->input(), fp.pairs, scene->settings, fp.T);
  const ImplicitPoseGradient g2(scene->input(), fp.pairs, two, fp.T);
  ASSERT_TRUE(g1.valid());
  ASSERT_TRUE(g2.valid());
  EXPECT_TRUE(g1.system().A == g2.system().A);
  const Vector6d dL = (Vector6d() << 1, -2, 3, 0.5, 0.25, -1).finished();
  const auto v1 = g1.vectorJacobianProduct(dL), v2 = g2.vectorJacobianProduct(dL);
  EXPECT_TRUE(v1.source_weights == v2.source_weights);
  EXPECT_TRUE(v1.target_weights == v2.target_weights);
  EXPECT_TRUE(v1.source_points == v2.source_points);
  EXPECT_TRUE(g1.poseJacobianTargetWeights() == g2.poseJacobianTargetWeights());
}

// The Jacobians written into a caller's matrix: the same values as the returned ones,
// whatever the matrix held, in its own storage when it already has the size, and
// -A^-1 times the partial derivatives.
TEST_P(ImplicitGradientCase, JacobiansIntoCallerStorage)
{
  const auto scene = makeScene(kPoints, kPoints, GetParam().k_d, GetParam().tau);
  const FixedPoint fp = converge(*scene, scene->input());
  const ImplicitPoseGradient grad(scene->input(), fp.pairs, scene->settings, fp.T);
  ASSERT_TRUE(grad.valid());
  const Eigen::MatrixXd Jwa = grad.poseJacobianSourceWeights();
  const Eigen::MatrixXd Jwb = grad.poseJacobianTargetWeights();
  const Eigen::MatrixXd Ja = grad.poseJacobianSourcePoints();
  ASSERT_EQ(Ja.cols(), 3 * Jwa.cols());

  Eigen::MatrixXd out = Eigen::MatrixXd::Constant(6, Jwa.cols(), 7.0);
  const double* storage = out.data();
  grad.poseJacobianSourceWeights(out);
  EXPECT_EQ(out.data(), storage);
  EXPECT_TRUE(out == Jwa);
  Eigen::MatrixXd wrong_size = Eigen::MatrixXd::Constant(2, 3, 7.0);
  grad.poseJacobianTargetWeights(wrong_size);
  EXPECT_TRUE(wrong_size == Jwb);
  Eigen::MatrixXd points;
  grad.poseJacobianSourcePoints(points);
  EXPECT_TRUE(points == Ja);

  const Eigen::MatrixXd solved
      = -grad.system().A.fullPivLu().solve(grad.partialSourcePoints());
  EXPECT_LE((Ja - solved).cwiseAbs().maxCoeff(),
            1e-9 * std::max(1.0, solved.cwiseAbs().maxCoeff()));
  EXPECT_GT(Ja.cwiseAbs().maxCoeff(), 0.0);
}

INSTANTIATE_TEST_SUITE_P(
    ImplicitGradient,
    ImplicitGradientCase,
    ::testing::Values(Case{ 1, 1.0 }, Case{ 3, 0.5 }, Case{ 5, 1.0 }),
    [](const ::testing::TestParamInfo<Case>& info) {
      return info.param.k_d == 1 ? std::string("Hard")
                                 : "SoftK" + std::to_string(info.param.k_d);
    });

// Away from the fixed point, and for unobservable or invalid poses, the
// gradient is refused and everything returned is finite (zeros).
TEST(ImplicitGradient, RefusesUnconvergedAndDegenerate)
{
  const auto scene = makeScene(kPoints, kPoints, 3, 0.5);
  const FixedPoint fp = converge(*scene, scene->input());
  auto allFinite = [](const ImplicitPoseGradient& g) {
    const auto v = g.vectorJacobianProduct(Vector6d::Ones());
    return g.poseJacobianSourceWeights().allFinite()
           && g.poseJacobianTargetWeights().allFinite()
           && g.poseJacobianSourcePoints().allFinite() && v.source_weights.allFinite()
           && v.target_weights.allFinite() && v.source_points.allFinite();
  };
  {
    // 1 mm and 0.06 degrees off the fixed point.
    const Eigen::Matrix4d off
        = leftPerturb((Vector6d() << 0.001, 0, 0, 0.001, 0, 0).finished(), fp.T);
    const ImplicitPoseGradient g(scene->input(), fp.pairs, scene->settings, off);
    EXPECT_EQ(g.status(), GradientStatus::not_converged);
    EXPECT_GT(g.fixedPointStep(), kMaxFixedPointStep);
    EXPECT_TRUE(allFinite(g));
    EXPECT_EQ(g.vectorJacobianProduct(Vector6d::Ones()).source_weights.norm(), 0.0);
  }
  {
    Eigen::Matrix4d bad = fp.T;
    bad(0, 0) = std::numeric_limits<double>::quiet_NaN();
    const ImplicitPoseGradient g(scene->input(), fp.pairs, scene->settings, bad);
    EXPECT_EQ(g.status(), GradientStatus::invalid_input);
    EXPECT_TRUE(allFinite(g));
    Eigen::Matrix4d sheared = fp.T;
    sheared(0, 1) += 0.01;
    EXPECT_EQ(ImplicitPoseGradient(scene->input(), fp.pairs, scene->settings, sheared)
                  .status(),
              GradientStatus::invalid_input);
    const std::vector<FactorPair> wrong(3);
    EXPECT_EQ(
        ImplicitPoseGradient(scene->input(), wrong, scene->settings, fp.T).status(),
        GradientStatus::invalid_input);
  }
  {
    // All source weights zero: A = 0.
    const std::vector<double> zero(scene->wa.size(), 0.0);
    const ImplicitPoseGradient g(
        scene->input(nullptr, &zero), fp.pairs, scene->settings, fp.T);
    EXPECT_EQ(g.status(), GradientStatus::ill_conditioned);
    EXPECT_TRUE(allFinite(g));
  }
  {
    // Collinear clouds: the rotation about the line is unobservable.
    Scene line;
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-3.0, 3.0);
    for (int k = 0; k < 200; ++k) {
      line.source.emplace_back(static_cast<float>(u(rng)), 0.5f, 0.2f);
      line.target.emplace_back(static_cast<float>(u(rng)), 0.5f, 0.2f);
      line.wa.push_back(1.0);
      line.wb.push_back(1.0);
      line.active.push_back(k);
    }
    KdTree source_tree;
    source_tree.build(line.source);
    line.target_tree = std::make_unique<KdTree>();
    line.target_tree->build(line.target);
    computeCovariances(source_tree, line.source, 20, 1e-3, 1, line.source_cov);
    computeCovariances(*line.target_tree, line.target, 20, 1e-3, 1, line.target_cov);
    line.settings.num_neighbours = 3;
    line.settings.max_sq_distance = 4.0;
    WgicpFactor factor(line.input(), kdTreeSearch(*line.target_tree), line.settings);
    factor.linearize(Eigen::Matrix4d::Identity());
    const ImplicitPoseGradient g(
        line.input(), factor.pairs(), line.settings, Eigen::Matrix4d::Identity());
    EXPECT_EQ(g.status(), GradientStatus::ill_conditioned)
        << "rcond " << g.reciprocalCondition();
    EXPECT_LT(g.reciprocalCondition(), kMinReciprocalCondition);
    EXPECT_TRUE(allFinite(g));
  }
}

// dL/dxi from dL/dT for the left perturbation, by finite differences.
TEST(ImplicitGradient, LeftPerturbationChainRule)
{
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Matrix4d T
      = leftPerturb((Vector6d() << 0.3, -0.2, 0.5, 1.0, -2.0, 0.5).finished(),
                    Eigen::Matrix4d::Identity());
  Eigen::Matrix4d C;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      C(r, c) = n(rng);
  auto loss = [&](const Eigen::Matrix4d& X) {
    return (C.array() * X.array()).sum() + 0.5 * X.squaredNorm();
  };
  const Eigen::Matrix4d dL_dT = C + T;
  const Vector6d analytic = leftPerturbationGradient(dL_dT, T);
  Vector6d fd;
  const double h = 1e-6;
  for (int k = 0; k < 6; ++k) {
    Vector6d e = Vector6d::Zero();
    e[k] = h;
    fd[k] = (loss(expSE3(e) * T) - loss(expSE3(-e) * T)) / (2.0 * h);
  }
  EXPECT_LE((analytic - fd).norm(), 1e-8 * fd.norm());
}

TEST(TrainingLosses, FrobeniusPoseLoss)
{
  const Eigen::Matrix4d T_gt
      = leftPerturb((Vector6d() << 0.1, 0.0, -0.2, 0.5, 0.1, 0.0).finished(),
                    Eigen::Matrix4d::Identity());
  const Eigen::Matrix4d T = leftPerturb(
      (Vector6d() << 0.01, 0.02, -0.01, 0.03, 0.0, -0.02).finished(), T_gt);
  const PoseLoss L = frobeniusPoseLoss(T, T_gt);
  EXPECT_NEAR(L.value, (T - T_gt).norm(), 1e-9);
  const double h = 1e-6;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      Eigen::Matrix4d Tp = T, Tm = T;
      Tp(r, c) += h;
      Tm(r, c) -= h;
      const double fd
          = (frobeniusPoseLoss(Tp, T_gt).value - frobeniusPoseLoss(Tm, T_gt).value)
            / (2 * h);
      EXPECT_NEAR(L.gradient(r, c), fd, 1e-8);
    }
  }
  // Smooth and finite at the minimum.
  const PoseLoss zero = frobeniusPoseLoss(T_gt, T_gt);
  EXPECT_NEAR(zero.value, 1e-6, 1e-18);
  EXPECT_TRUE(zero.gradient.allFinite());
  EXPECT_EQ(zero.gradient.norm(), 0.0);
}

TEST(TrainingLosses, SigmoidRejectionGradient)
{
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int n = 120;
  Eigen::VectorXd w(n), c(n);
  for (int k = 0; k < n; ++k) {
    w[k] = u(rng);
    c[k] = u(rng) - 0.5;
  }
  const SigmoidRejection fwd = sigmoidRejection(w);
  EXPECT_NEAR(fwd.z.mean(), 0.0, 1e-12);
  EXPECT_NEAR(fwd.z.squaredNorm() / n, 1.0, 1e-9);
  const Eigen::VectorXd analytic = sigmoidRejectionBackward(fwd, c);
  Eigen::VectorXd fd(n);
  const double h = 1e-5;
  for (int k = 0; k < n; ++k) {
    Eigen::VectorXd wp = w, wm = w;
    wp[k] += h;
    wm[k] -= h;
    fd[k] = (c.dot(sigmoidRejection(wp).weights) - c.dot(sigmoidRejection(wm).weights))
            / (2 * h);
  }
  EXPECT_LE((analytic - fd).norm(), 1e-8 * fd.norm());
  // Constant weights: 0.5 everywhere, finite gradient.
  const SigmoidRejection flat = sigmoidRejection(Eigen::VectorXd::Constant(10, 0.7));
  EXPECT_TRUE((flat.weights.array() == 0.5).all());
  EXPECT_TRUE(sigmoidRejectionBackward(flat, Eigen::VectorXd::Ones(10)).allFinite());
}

} // namespace test_implicit_gradient
