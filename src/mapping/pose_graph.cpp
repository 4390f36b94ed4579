// Pose graph optimisation with Ceres (mapping/pose_graph.h). Ceres stays in this
// file: the header only holds Eigen data.
#include <pcl_wgicp/mapping/pose_graph.h>

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <stdexcept>
#include <string>

namespace pcl_wgicp
{
namespace mapping
{

namespace
{

/** Largest |R^T R - I| accepted as a rotation; float-derived poses are ~1e-7 off. */
constexpr double kRigidTolerance = 1e-5;

/** True when T is a finite rigid transform (up to kRigidTolerance). */
bool
isRigid(const Eigen::Matrix4d& T)
{
  if (!T.allFinite())
    return false;
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Eigen::RowVector4d bottom(0.0, 0.0, 0.0, 1.0);
  return (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff()
             <= kRigidTolerance
         && R.determinant() > 0.0
         && (T.row(3) - bottom).cwiseAbs().maxCoeff() <= kRigidTolerance;
}

/** T with its rotation projected back onto SO(3) and an exact last row. */
Eigen::Matrix4d
orthonormalised(const Eigen::Matrix4d& T)
{
  Eigen::Matrix4d out = T;
  const Eigen::Quaterniond q(Eigen::Matrix3d(T.topLeftCorner<3, 3>()));
  out.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix();
  out.row(3) << 0.0, 0.0, 0.0, 1.0;
  return out;
}

/** The whitened error of one edge, L^T xi with information = L L^T (pose_graph.h).
 * Parameters: q_from (x, y, z, w), t_from, q_to, t_to, each T_world_node. */
struct EdgeError {
  EdgeError(const Eigen::Matrix4d& measurement, const core::Matrix6d& sqrt_information)
      : q_z(Eigen::Matrix3d(measurement.topLeftCorner<3, 3>())),
        t_z(measurement.topRightCorner<3, 1>()), sqrt_info(sqrt_information)
  {
    q_z.normalize();
  }

  template <typename T>
  bool operator()(const T* q_from_data,
                  const T* t_from_data,
                  const T* q_to_data,
                  const T* t_to_data,
                  T* residual) const
  {
    using Quaternion = Eigen::Quaternion<T>;
    using Vector3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Quaternion> q_from(q_from_data), q_to(q_to_data);
    const Eigen::Map<const Vector3> t_from(t_from_data), t_to(t_to_data);

    // E = T_from^{-1} T_to.
    const Quaternion q_from_inverse = q_from.conjugate();
    const Quaternion q_e = q_from_inverse * q_to;
    const Vector3 t_e = q_from_inverse * (t_to - t_from);

    // E = Exp(xi) Z: exp(omega) = R_E R_Z^T, v = t_E - R_E R_Z^T t_Z.
    Quaternion dq = q_e * q_z.conjugate().template cast<T>();
    if (dq.w() < T(0)) // q and -q are the same rotation; take the short way
      dq.coeffs() = -dq.coeffs();
    Eigen::Matrix<T, 6, 1> xi;
    xi.template head<3>() = T(2) * dq.vec();
    xi.template tail<3>() = t_e - dq * t_z.template cast<T>();

    Eigen::Map<Eigen::Matrix<T, 6, 1>> whitened(residual);
    whitened = sqrt_info.template cast<T>() * xi;
    return true;
  }

  Eigen::Quaterniond q_z;
  Eigen::Vector3d t_z;
  core::Matrix6d sqrt_info; ///< L^T

  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
};

void
checkNode(std::size_t node, std::size_t count, const char* where)
{
  if (node >= count)
    throw std::out_of_range(std::string("pcl_wgicp::mapping::PoseGraph::") + where
                            + ": unknown node " + std::to_string(node));
}

} // namespace

std::size_t
PoseGraph::addNode(const Eigen::Matrix4d& pose)
{
  if (!isRigid(pose))
    throw std::invalid_argument(
        "pcl_wgicp::mapping::PoseGraph::addNode: the pose is not a finite rigid "
        "transform");
  poses_.push_back(orthonormalised(pose));
  fixed_.push_back(poses_.size() == 1 ? 1 : 0); // node 0 fixes the gauge
  return poses_.size() - 1;
}

void
PoseGraph::addEdge(const PoseGraphEdge& edge)
{
  const std::string where = "pcl_wgicp::mapping::PoseGraph::addEdge: ";
  if (edge.from >= poses_.size() || edge.to >= poses_.size())
    throw std::invalid_argument(where + "unknown node (" + std::to_string(edge.from)
                                + " -> " + std::to_string(edge.to) + ", "
                                + std::to_string(poses_.size()) + " nodes)");
  if (edge.from == edge.to)
    throw std::invalid_argument(where + "an edge needs two different nodes");
  if (!isRigid(edge.measurement))
    throw std::invalid_argument(where
                                + "the measurement is not a finite rigid transform");
  const core::Matrix6d& info = edge.information;
  if (!info.allFinite())
    throw std::invalid_argument(where + "the information is not finite");
  const double scale = std::max(1.0, info.cwiseAbs().maxCoeff());
  if ((info - info.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale)
    throw std::invalid_argument(where + "the information is not symmetric");
  if (info.llt().info() != Eigen::Success)
    throw std::invalid_argument(where + "the information is not positive definite");

  PoseGraphEdge stored = edge;
  stored.measurement = orthonormalised(edge.measurement);
  edges_.push_back(stored);
}

void
PoseGraph::setFixed(std::size_t node, bool fixed)
{
  checkNode(node, poses_.size(), "setFixed");
  fixed_[node] = fixed ? 1 : 0;
}

bool
PoseGraph::isFixed(std::size_t node) const
{
  checkNode(node, poses_.size(), "isFixed");
  return fixed_[node] != 0;
}

double
PoseGraph::whitenedResidualNorm(std::size_t e) const
{
  if (e >= edges_.size())
    throw std::out_of_range(
        "pcl_wgicp::mapping::PoseGraph::whitenedResidualNorm: unknown "
        "edge "
        + std::to_string(e));
  const PoseGraphEdge& edge = edges_[e];
  const EdgeError error(edge.measurement, edge.information.llt().matrixU());
  auto parameters
      = [](const Eigen::Matrix4d& T, Eigen::Quaterniond& q, Eigen::Vector3d& t) {
          q = Eigen::Quaterniond(Eigen::Matrix3d(T.topLeftCorner<3, 3>())).normalized();
          t = T.topRightCorner<3, 1>();
        };
  Eigen::Quaterniond q_from, q_to;
  Eigen::Vector3d t_from, t_to;
  parameters(poses_[edge.from], q_from, t_from);
  parameters(poses_[edge.to], q_to, t_to);
  core::Vector6d whitened;
  error(q_from.coeffs().data(),
        t_from.data(),
        q_to.coeffs().data(),
        t_to.data(),
        whitened.data());
  return whitened.norm();
}

const Eigen::Matrix4d&
PoseGraph::getPose(std::size_t i) const
{
  checkNode(i, poses_.size(), "getPose");
  return poses_[i];
}

PoseGraphSummary
PoseGraph::optimize(const PoseGraphOptions& options)
{
  if (options.max_iterations < 1 || options.threads < 1
      || !std::isfinite(options.robust_scale) || options.robust_scale <= 0.0)
    throw std::invalid_argument(
        "pcl_wgicp::mapping::PoseGraph::optimize: need max_iterations >= 1, "
        "threads >= 1 and a finite robust_scale > 0");
  PoseGraphSummary out;
  if (edges_.empty()) {
    out.converged = true;
    out.message = "no edges: nothing to optimise";
    return out;
  }

  // Ceres works on copies: quaternion (x, y, z, w) and translation per node.
  const std::size_t n = poses_.size();
  std::vector<std::array<double, 4>> rotations(n);
  std::vector<std::array<double, 3>> translations(n);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Map<Eigen::Quaterniond>(rotations[i].data())
        = Eigen::Quaterniond(Eigen::Matrix3d(poses_[i].topLeftCorner<3, 3>()))
              .normalized();
    Eigen::Map<Eigen::Vector3d>(translations[i].data())
        = poses_[i].topRightCorner<3, 1>();
  }

  // Declared before the problem, which borrows them, so they outlive it.
  ceres::EigenQuaternionManifold quaternion_manifold;
  ceres::CauchyLoss cauchy(options.robust_scale);
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);

  std::vector<char> used(n, 0);
  for (const PoseGraphEdge& e : edges_) {
    // information = L L^T; the residual L^T xi has squared norm xi^T I xi.
    const core::Matrix6d sqrt_info = e.information.llt().matrixU();
    auto* cost = new ceres::AutoDiffCostFunction<EdgeError, 6, 4, 3, 4, 3>(
        new EdgeError(e.measurement, sqrt_info));
    problem.AddResidualBlock(cost,
                             e.robust ? &cauchy : nullptr,
                             rotations[e.from].data(),
                             translations[e.from].data(),
                             rotations[e.to].data(),
                             translations[e.to].data());
    used[e.from] = used[e.to] = 1;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!used[i])
      continue;
    problem.SetManifold(rotations[i].data(), &quaternion_manifold);
    if (fixed_[i]) {
      problem.SetParameterBlockConstant(rotations[i].data());
      problem.SetParameterBlockConstant(translations[i].data());
    }
  }

  ceres::Solver::Options solver_options;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  const bool sparse
      = solver_options.sparse_linear_algebra_library_type != ceres::NO_SPARSE
        && ceres::IsSparseLinearAlgebraLibraryTypeAvailable(
            solver_options.sparse_linear_algebra_library_type);
  solver_options.linear_solver_type
      = sparse ? ceres::SPARSE_NORMAL_CHOLESKY : ceres::DENSE_QR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.num_threads = options.threads;
  // Tighter than Ceres' defaults (1e-6, 1e-10, 1e-8): a relative cost change of 1e-10
  // still leaves ~1e-6 in the poses, so stop on the step size instead.
  solver_options.function_tolerance = 1e-14;
  solver_options.gradient_tolerance = 1e-10;
  solver_options.parameter_tolerance = 1e-10;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;

  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);

  // summary.iterations starts with the initial point (iteration 0).
  out.iterations = summary.iterations.empty()
                       ? 0
                       : static_cast<int>(summary.iterations.size()) - 1;
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  out.message = summary.BriefReport();
  out.converged = summary.termination_type == ceres::CONVERGENCE;

  bool finite = summary.IsSolutionUsable() && std::isfinite(summary.final_cost);
  for (std::size_t i = 0; finite && i < n; ++i)
    finite = Eigen::Map<const Eigen::Vector4d>(rotations[i].data()).allFinite()
             && Eigen::Map<const Eigen::Vector3d>(translations[i].data()).allFinite();
  if (!finite) {
    out.converged = false;
    out.final_cost = out.initial_cost;
    out.message += " (poses left unchanged)";
    return out;
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!used[i] || fixed_[i])
      continue;
    const Eigen::Quaterniond q
        = Eigen::Map<const Eigen::Quaterniond>(rotations[i].data()).normalized();
    poses_[i].topLeftCorner<3, 3>() = q.toRotationMatrix();
    poses_[i].topRightCorner<3, 1>()
        = Eigen::Map<const Eigen::Vector3d>(translations[i].data());
  }
  return out;
}

} // namespace mapping
} // namespace pcl_wgicp
