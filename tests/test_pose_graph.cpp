// Tests for pcl_wgicp/mapping/pose_graph.h: exact loops, drift correction, robust
// loop edges, information weighting, the residual convention, bad input.
#include <pcl_wgicp/mapping/pose_graph.h>

#include <pcl_wgicp/core/se3.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_pose_graph
{

using pcl_wgicp::core::Matrix6d;
using pcl_wgicp::core::Vector6d;
using pcl_wgicp::mapping::PoseGraph;
using pcl_wgicp::mapping::PoseGraphEdge;
using pcl_wgicp::mapping::PoseGraphOptions;
using pcl_wgicp::mapping::PoseGraphSummary;
namespace core = pcl_wgicp::core;

namespace
{

constexpr double kPi = 3.14159265358979323846;
using Poses = std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>>;

/** Deterministic uniform numbers in [-1, 1) (no <random> distributions: portable). */
class Uniform
{
public:
  explicit Uniform(std::uint64_t seed) : state_(seed) {}
  double operator()()
  {
    state_ += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * 0x1.0p-52 - 1.0;
  }
  /** A twist with rotation components in [-r, r) rad and translation in [-t, t) m. */
  Vector6d twist(double r, double t)
  {
    Vector6d xi;
    for (int k = 0; k < 6; ++k)
      xi[k] = (k < 3 ? r : t) * (*this)();
    return xi;
  }

private:
  std::uint64_t state_;
};

Eigen::Matrix4d
pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t)
{
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = R;
  T.topRightCorner<3, 1>() = t;
  return T;
}

Eigen::Matrix4d
relative(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b)
{
  return a.inverse() * b;
}

/** Translation error (m) and rotation error (rad) of estimate vs truth. */
double
translationError(const Eigen::Matrix4d& estimate, const Eigen::Matrix4d& truth)
{
  return (estimate.topRightCorner<3, 1>() - truth.topRightCorner<3, 1>()).norm();
}

double
rotationError(const Eigen::Matrix4d& estimate, const Eigen::Matrix4d& truth)
{
  return core::rotationAngle(estimate.topLeftCorner<3, 3>().transpose()
                             * truth.topLeftCorner<3, 3>());
}

PoseGraphEdge
edge(std::size_t from,
     std::size_t to,
     const Eigen::Matrix4d& measurement,
     const Matrix6d& information = Matrix6d::Identity(),
     bool robust = false)
{
  PoseGraphEdge e;
  e.from = from;
  e.to = to;
  e.measurement = measurement;
  e.information = information;
  e.robust = robust;
  return e;
}

/** A wavy 3D circle of n poses, radius 10 m, heading along the circle. */
Poses
circle(std::size_t n)
{
  Poses truth;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = 2.0 * kPi * i / n;
    const Eigen::Matrix3d R
        = (Eigen::AngleAxisd(a + 0.5 * kPi, Eigen::Vector3d::UnitZ())
           * Eigen::AngleAxisd(0.1 * std::sin(3.0 * a), Eigen::Vector3d::UnitX()))
              .toRotationMatrix();
    truth.push_back(pose(
        R, Eigen::Vector3d(10.0 * std::cos(a), 10.0 * std::sin(a), std::sin(2.0 * a))));
  }
  return truth;
}

} // namespace

TEST(PoseGraph, ExactSquareLoopFromPerturbedStart)
{
  // Four corners of a 10 m square, turning 90 degrees at each, plus the closing edge.
  Poses truth;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Matrix3d R(Eigen::AngleAxisd(0.5 * kPi * i, Eigen::Vector3d::UnitZ()));
    const Eigen::Vector3d corners[]
        = { { 0, 0, 0 }, { 10, 0, 0 }, { 10, 10, 0 }, { 0, 10, 0 } };
    truth.push_back(pose(R, corners[i]));
  }
  Uniform u(3);
  PoseGraph graph;
  for (int i = 0; i < 4; ++i)
    graph.addNode(i == 0 ? truth[0] : core::leftPerturb(u.twist(0.15, 0.8), truth[i]));
  for (int i = 0; i < 4; ++i)
    graph.addEdge(edge(i, (i + 1) % 4, relative(truth[i], truth[(i + 1) % 4])));
  EXPECT_TRUE(graph.isFixed(0));

  const PoseGraphSummary s = graph.optimize();
  EXPECT_TRUE(s.converged) << s.message;
  EXPECT_GT(s.initial_cost, 0.1);
  EXPECT_LT(s.final_cost, 1e-14);
  EXPECT_GT(s.iterations, 0);
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT(translationError(graph.getPose(i), truth[i]), 1e-6) << "node " << i;
    EXPECT_LT(rotationError(graph.getPose(i), truth[i]), 1e-6) << "node " << i;
  }
  EXPECT_EQ(graph.getPose(0), truth[0]); // fixed: bit for bit
}

TEST(PoseGraph, ExactCircleWithCrossEdges)
{
  const std::size_t n = 20;
  const Poses truth = circle(n);
  Uniform u(5);
  PoseGraph graph;
  for (std::size_t i = 0; i < n; ++i)
    graph.addNode(i == 0 ? truth[0] : core::leftPerturb(u.twist(0.1, 0.5), truth[i]));
  // Odometry, the loop closure, and a few skips, with assorted SPD informations.
  const auto information = [&]() {
    Matrix6d A = Matrix6d::Random() * 0.3;
    return Matrix6d(A * A.transpose() + Matrix6d::Identity());
  };
  for (std::size_t i = 0; i < n; ++i)
    graph.addEdge(
        edge(i, (i + 1) % n, relative(truth[i], truth[(i + 1) % n]), information()));
  for (std::size_t i = 0; i + 5 < n; i += 4)
    graph.addEdge(edge(i + 5, i, relative(truth[i + 5], truth[i]), information()));
  EXPECT_EQ(graph.numNodes(), n);
  EXPECT_EQ(graph.numEdges(), n + 4);

  PoseGraphOptions options;
  options.threads = 2;
  const PoseGraphSummary s = graph.optimize(options);
  EXPECT_TRUE(s.converged) << s.message;
  EXPECT_LT(s.final_cost, 1e-14);
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_LT(translationError(graph.getPose(i), truth[i]), 1e-6) << "node " << i;
    EXPECT_LT(rotationError(graph.getPose(i), truth[i]), 1e-6) << "node " << i;
    // The poses stay rigid.
    const Eigen::Matrix3d R = graph.getPose(i).topLeftCorner<3, 3>();
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  }
}

TEST(PoseGraph, LoopClosureRemovesOdometryDrift)
{
  // Odometry with a constant bias per step (+0.01 rad yaw, +3 % forward) around a
  // 40-node circle, and one exact loop edge 1e4 times more certain.
  const std::size_t n = 40;
  const Poses truth = circle(n);
  Vector6d bias;
  bias << 0.0, 0.0, 0.01, 0.03 * 2.0 * kPi * 10.0 / n, 0.0, 0.0;
  PoseGraph graph;
  Poses chained{ truth[0] };
  std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>> odometry;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    odometry.push_back(relative(truth[i], truth[i + 1]) * core::expSE3(bias));
    chained.push_back(chained.back() * odometry.back());
  }
  for (const auto& T : chained)
    graph.addNode(T);
  for (std::size_t i = 0; i + 1 < n; ++i)
    graph.addEdge(edge(i, i + 1, odometry[i]));
  graph.addEdge(
      edge(n - 1, 0, relative(truth[n - 1], truth[0]), 1e4 * Matrix6d::Identity()));

  const double before = translationError(chained[n - 1], truth[n - 1]);
  const double rotation_before = rotationError(chained[n - 1], truth[n - 1]);
  ASSERT_GT(before, 2.0); // the drift is real
  const PoseGraphSummary s = graph.optimize();
  EXPECT_TRUE(s.converged) << s.message;
  EXPECT_LT(s.final_cost, 0.1 * s.initial_cost);
  const double after = translationError(graph.getPose(n - 1), truth[n - 1]);
  EXPECT_LT(after, 0.1 * before) << before << " -> " << after;
  EXPECT_LT(rotationError(graph.getPose(n - 1), truth[n - 1]), 0.1 * rotation_before);
  // The correction spreads along the chain: the worst node improves too.
  double worst_before = 0.0, worst_after = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    worst_before = std::max(worst_before, translationError(chained[i], truth[i]));
    worst_after = std::max(worst_after, translationError(graph.getPose(i), truth[i]));
  }
  EXPECT_LT(worst_after, 0.5 * worst_before);
}

namespace
{

/** Largest translation error of a graph's poses against the truth. */
double
worstError(const PoseGraph& graph, const Poses& truth)
{
  double worst = 0.0;
  for (std::size_t i = 0; i < truth.size(); ++i)
    worst = std::max(worst, translationError(graph.getPose(i), truth[i]));
  return worst;
}

/** A 12-node zigzag with exact odometry and skip edges plus one loop edge 0 -> 11
 * that is 10 m wrong sideways, solved from the truth. All edges have the same
 * information, sigma 0.01 rad and 0.1 m (a lidar odometry's typical accuracy). */
double
solveWithWrongLoop(bool robust, PoseGraphSummary& s)
{
  const std::size_t n = 12;
  Poses truth;
  for (std::size_t i = 0; i < n; ++i)
    truth.push_back(pose(Eigen::Matrix3d(Eigen::AngleAxisd(0.2 * std::sin(double(i)),
                                                           Eigen::Vector3d::UnitZ())),
                         Eigen::Vector3d(2.0 * i, (i % 2) * 0.5, 0.0)));
  Matrix6d info = Matrix6d::Identity();
  info.diagonal() << 1e4, 1e4, 1e4, 100.0, 100.0, 100.0;
  PoseGraph graph;
  for (const auto& T : truth)
    graph.addNode(T);
  for (std::size_t i = 0; i + 1 < n; ++i) {
    graph.addEdge(edge(i, i + 1, relative(truth[i], truth[i + 1]), info));
    if (i + 2 < n)
      graph.addEdge(edge(i, i + 2, relative(truth[i], truth[i + 2]), info));
  }
  const Eigen::Matrix4d wrong = relative(truth[0], truth[n - 1])
                                * pose(Eigen::Matrix3d::Identity(), { 0, 10, 0 });
  graph.addEdge(edge(0, n - 1, wrong, info, robust));
  s = graph.optimize();
  return worstError(graph, truth);
}

} // namespace

TEST(PoseGraph, CauchyLossResistsAWrongLoopEdge)
{
  PoseGraphSummary plain_summary, robust_summary;
  const double plain = solveWithWrongLoop(false, plain_summary);
  const double robust = solveWithWrongLoop(true, robust_summary);
  EXPECT_TRUE(plain_summary.converged) << plain_summary.message;
  EXPECT_TRUE(robust_summary.converged) << robust_summary.message;
  EXPECT_GT(plain, 1.0);           // least squares bends the graph by metres
  EXPECT_LT(robust, 0.1);          // the Cauchy loss barely moves it
  EXPECT_LT(robust, 0.05 * plain); // compared with the same edge non-robust
  // At the truth only the wrong edge costs: whitened residual 10 m / 0.1 m = 100, so
  // 1/2 100^2 plain and 1/2 c^2 log(1 + 100^2 / c^2) with the Cauchy loss (c = 1).
  EXPECT_NEAR(plain_summary.initial_cost, 0.5 * 1e4, 1e-6);
  EXPECT_NEAR(robust_summary.initial_cost, 0.5 * std::log(1.0 + 1e4), 1e-6);
}

TEST(PoseGraph, InformationWeightsTheMean)
{
  // Two contradicting 1-D measurements of node 1: x = 1 (information 1) and x = 2
  // (information 3); the optimum is the weighted mean 1.75.
  PoseGraph graph;
  graph.addNode(Eigen::Matrix4d::Identity());
  graph.addNode(pose(Eigen::Matrix3d::Identity(), { 0.3, 0.2, -0.1 }));
  graph.addEdge(edge(0, 1, pose(Eigen::Matrix3d::Identity(), { 1, 0, 0 })));
  graph.addEdge(edge(0,
                     1,
                     pose(Eigen::Matrix3d::Identity(), { 2, 0, 0 }),
                     3.0 * Matrix6d::Identity()));
  const PoseGraphSummary s = graph.optimize();
  EXPECT_TRUE(s.converged) << s.message;
  const Eigen::Matrix4d& T = graph.getPose(1);
  EXPECT_NEAR(T(0, 3), 1.75, 1e-6);
  EXPECT_NEAR(T(1, 3), 0.0, 1e-6);
  EXPECT_NEAR(T(2, 3), 0.0, 1e-6);
  EXPECT_LT(core::rotationAngle(T.topLeftCorner<3, 3>()), 1e-6);
  // Remaining cost: 1/2 (1 * 0.75^2 + 3 * 0.25^2).
  EXPECT_NEAR(s.final_cost, 0.5 * (0.5625 + 0.1875), 1e-9);
}

TEST(PoseGraph, ResidualIsTheLeftPerturbationInRotationTranslationOrder)
{
  // E = T_from^{-1} T_to = Exp(xi) Z for a small known xi: the cost must be
  // 1/2 xi^T I xi for a general (non-diagonal) information.
  Vector6d xi;
  xi << 0.010, -0.020, 0.015, 0.030, -0.050, 0.020;
  // A different scale per axis (pins the order) and strong correlations between all
  // of them, signed so the rotation-translation terms add up (pins the signs):
  // I = D^1/2 (0.4 1 + 0.6 s s^T) D^1/2 with s = sign(xi).
  const Vector6d scale = (Vector6d() << 1.0, 20.0, 300.0, 4.0, 50.0, 600.0).finished();
  const Vector6d signs = xi.cwiseSign();
  const Matrix6d correlation
      = 0.4 * Matrix6d::Identity() + 0.6 * signs * signs.transpose();
  const Matrix6d information
      = scale.cwiseSqrt().asDiagonal() * correlation * scale.cwiseSqrt().asDiagonal();
  ASSERT_EQ(information.llt().info(), Eigen::Success);
  const double expected = 0.5 * xi.dot(information * xi);

  // Poses as twists (rotation vector, translation). The second pair turns through
  // +-pi; in the third, T_from's and T_to's quaternions (as Eigen converts them) lie
  // in opposite hemispheres, so R_E R_Z^T comes out with w < 0: the error must take
  // the short way.
  const Vector6d cases[][2]
      = { { (Vector6d() << 0.3, -0.5, 1.2, 4.0, -2.0, 1.0).finished(),
            (Vector6d() << -0.4, 0.2, 0.7, 1.5, 2.5, -0.5).finished() },
          { (Vector6d() << 0.0, 0.1, 3.0, -3.0, 1.0, 0.0).finished(),
            (Vector6d() << 0.05, 0.0, 0.6, 2.0, 0.0, 0.1).finished() },
          { (Vector6d() << 0.0, 0.0, -2.5, 1.0, 2.0, 3.0).finished(),
            (Vector6d() << 0.1, 0.0, 2.0, 1.0, -1.0, 0.5).finished() } };
  for (const auto& c : cases) {
    const Eigen::Matrix4d T_from = core::expSE3(c[0]), Z = core::expSE3(c[1]);
    for (const bool both_fixed : { false, true }) {
      PoseGraph graph;
      graph.addNode(T_from);
      graph.addNode(T_from * core::expSE3(xi) * Z);
      graph.addEdge(edge(0, 1, Z, information));
      if (both_fixed)
        graph.setFixed(1);
      // The residual the solver starts from: cost = 1/2 |L^T xi|^2.
      const double chi = graph.whitenedResidualNorm(0);
      EXPECT_NEAR(0.5 * chi * chi, expected, 1e-3 * expected);
      EXPECT_THROW(graph.whitenedResidualNorm(1), std::out_of_range);
      const PoseGraphSummary s = graph.optimize();
      EXPECT_NEAR(s.initial_cost, expected, 1e-3 * expected)
          << "both fixed " << both_fixed << ", T_from " << c[0].transpose();
      EXPECT_TRUE(s.converged) << s.message;
      if (both_fixed) {
        EXPECT_NEAR(s.final_cost, expected, 1e-3 * expected);
      } else {
        EXPECT_LT(s.final_cost, 1e-16);
        const Eigen::Matrix4d E = relative(graph.getPose(0), graph.getPose(1));
        EXPECT_LT((E - Z).cwiseAbs().maxCoeff(), 1e-8);
      }
    }

    // Swapping the edge direction measures Z^{-1}: same minimum, same pose.
    PoseGraph reversed;
    reversed.addNode(T_from);
    reversed.addNode(T_from * core::expSE3(xi) * Z);
    reversed.addEdge(edge(1, 0, Z.inverse(), information));
    EXPECT_TRUE(reversed.optimize().converged);
    EXPECT_LT(
        (relative(reversed.getPose(0), reversed.getPose(1)) - Z).cwiseAbs().maxCoeff(),
        1e-8);
  }
}

TEST(PoseGraph, FixedAndIsolatedNodesStay)
{
  const Poses truth = circle(6);
  Uniform u(4);
  PoseGraph graph;
  for (std::size_t i = 0; i < 6; ++i)
    graph.addNode(core::leftPerturb(u.twist(0.1, 0.5), truth[i]));
  graph.setFixed(0, false);
  graph.setFixed(2);
  EXPECT_FALSE(graph.isFixed(0));
  EXPECT_TRUE(graph.isFixed(2));
  // Nodes 0..4 form a chain anchored at node 2; node 5 has no edge.
  for (std::size_t i = 0; i < 4; ++i)
    graph.addEdge(edge(i, i + 1, relative(truth[i], truth[i + 1])));
  const Eigen::Matrix4d fixed_before = graph.getPose(2),
                        isolated_before = graph.getPose(5);
  const PoseGraphSummary s = graph.optimize();
  EXPECT_TRUE(s.converged) << s.message;
  EXPECT_GT(s.initial_cost, 0.01);
  EXPECT_EQ(graph.getPose(2), fixed_before);
  EXPECT_EQ(graph.getPose(5), isolated_before);
  for (std::size_t i = 0; i < 5; ++i) // exact relative to the anchor
    EXPECT_LT(
        (relative(graph.getPose(2), graph.getPose(i)) - relative(truth[2], truth[i]))
            .cwiseAbs()
            .maxCoeff(),
        1e-8)
        << "node " << i;

  PoseGraph no_edges;
  no_edges.addNode(truth[0]);
  const PoseGraphSummary none = no_edges.optimize();
  EXPECT_TRUE(none.converged);
  EXPECT_EQ(none.iterations, 0);
}

TEST(PoseGraph, IterationLimitKeepsFinitePoses)
{
  const std::size_t n = 20;
  const Poses truth = circle(n);
  Uniform u(9);
  PoseGraph graph;
  for (std::size_t i = 0; i < n; ++i)
    graph.addNode(i == 0 ? truth[0] : core::leftPerturb(u.twist(0.3, 2.0), truth[i]));
  for (std::size_t i = 0; i < n; ++i)
    graph.addEdge(edge(i, (i + 1) % n, relative(truth[i], truth[(i + 1) % n])));
  PoseGraphOptions options;
  options.max_iterations = 1;
  const PoseGraphSummary s = graph.optimize(options);
  EXPECT_FALSE(s.converged);
  EXPECT_EQ(s.iterations, 1);
  EXPECT_LE(s.final_cost, s.initial_cost);
  for (std::size_t i = 0; i < n; ++i)
    EXPECT_TRUE(graph.getPose(i).allFinite());
}

TEST(PoseGraph, BadInputThrows)
{
  PoseGraph graph;
  graph.addNode(Eigen::Matrix4d::Identity());
  graph.addNode(pose(Eigen::Matrix3d::Identity(), { 1, 0, 0 }));
  const Eigen::Matrix4d Z = pose(Eigen::Matrix3d::Identity(), { 1, 0, 0 });
  const double nan = std::numeric_limits<double>::quiet_NaN();

  EXPECT_THROW(graph.addEdge(edge(0, 2, Z)), std::invalid_argument); // unknown node
  EXPECT_THROW(graph.addEdge(edge(7, 1, Z)), std::invalid_argument);
  EXPECT_THROW(graph.addEdge(edge(1, 1, Z)), std::invalid_argument); // from == to

  Matrix6d info = Matrix6d::Identity();
  info(3, 3) = -1.0; // indefinite
  EXPECT_THROW(graph.addEdge(edge(0, 1, Z, info)), std::invalid_argument);
  EXPECT_THROW(graph.addEdge(edge(0, 1, Z, Matrix6d::Zero())), std::invalid_argument);
  info = Matrix6d::Identity();
  info(0, 5) = 0.5; // not symmetric
  EXPECT_THROW(graph.addEdge(edge(0, 1, Z, info)), std::invalid_argument);
  info = Matrix6d::Identity();
  info(2, 2) = nan;
  EXPECT_THROW(graph.addEdge(edge(0, 1, Z, info)), std::invalid_argument);

  Eigen::Matrix4d bad = Z;
  bad(1, 3) = nan;
  EXPECT_THROW(graph.addEdge(edge(0, 1, bad)), std::invalid_argument);
  bad = Z;
  bad.topLeftCorner<3, 3>() *= 2.0; // scaled, not rigid
  EXPECT_THROW(graph.addEdge(edge(0, 1, bad)), std::invalid_argument);
  bad = Z;
  bad(0, 0) = -1.0; // a reflection
  EXPECT_THROW(graph.addEdge(edge(0, 1, bad)), std::invalid_argument);
  EXPECT_THROW(graph.addNode(bad), std::invalid_argument);
  EXPECT_EQ(graph.numEdges(), 0u);
  EXPECT_EQ(graph.numNodes(), 2u);

  EXPECT_THROW(graph.setFixed(2), std::out_of_range);
  EXPECT_THROW(graph.getPose(2), std::out_of_range);

  graph.addEdge(edge(0, 1, Z));
  PoseGraphOptions options;
  options.max_iterations = 0;
  EXPECT_THROW(graph.optimize(options), std::invalid_argument);
  options = {};
  options.robust_scale = 0.0;
  EXPECT_THROW(graph.optimize(options), std::invalid_argument);
  options = {};
  options.threads = 0;
  EXPECT_THROW(graph.optimize(options), std::invalid_argument);
}

} // namespace test_pose_graph
