/**
 * A 3D pose graph: nodes are poses T_world_node, edges are measured relative poses
 * with an information matrix, solved by Levenberg-Marquardt (Ceres, hidden in the
 * .cpp so this header needs Eigen only).
 *
 * Edge error, in the library's LEFT-perturbation convention (core/se3.h): with the
 * estimate E = T_from^{-1} T_to and the measurement Z, the twist xi = (omega, v) with
 * E = Exp(xi) Z, to first order in the rotation:
 *   omega = 2 vec(q(R_E R_Z^T)) (quaternion with w >= 0), v = t_E - R_E R_Z^T t_Z,
 * and the edge costs 1/2 xi^T I xi.
 */
#pragma once

#include <pcl_wgicp/core/types.h>

#include <Eigen/Core>

#include <cstddef>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace mapping
{

/** \brief A measured relative pose between two nodes. */
struct PoseGraphEdge {
  std::size_t from = 0; ///< index of the first node
  std::size_t to = 0;   ///< index of the second node
  /** \brief Measured T_from_to (p_from = T p_to), a rigid transform, metres. */
  Eigen::Matrix4d measurement = Eigen::Matrix4d::Identity();
  /** \brief Information (inverse covariance) of the measurement, symmetric positive
   * definite, order (rx, ry, rz, tx, ty, tz) for a left perturbation
   * T_from_to <- Exp(xi) T_from_to (radians, metres). */
  core::Matrix6d information = core::Matrix6d::Identity();
  /** \brief Wrap the edge in a Cauchy loss (for loop closures that may be wrong). */
  bool robust = false;
};

/** \brief Solver settings of PoseGraph::optimize(). */
struct PoseGraphOptions {
  int max_iterations = 100;  ///< Levenberg-Marquardt iterations, >= 1
  double robust_scale = 1.0; ///< Cauchy scale c on the whitened residual norm, > 0:
                             ///< rho(s) = c^2 log(1 + s / c^2), s = r^T I r
  int threads = 1;           ///< threads for the residual evaluation, >= 1
};

/** \brief What PoseGraph::optimize() did. */
struct PoseGraphSummary {
  bool converged = false;    ///< the solver met a convergence criterion
  int iterations = 0;        ///< iterations run (accepted and rejected steps)
  double initial_cost = 0.0; ///< sum of 1/2 r^T I r (robust edges: 1/2 rho) before
  double final_cost = 0.0;   ///< the same after
  std::string message;       ///< the solver's report in one line
};

/** \brief A pose graph of T_world_node nodes and relative-pose edges. */
class PoseGraph
{
public:
  /** \brief Add a node.
   * \param[in] pose T_world_node, a rigid transform (its rotation is
   * re-orthonormalised) \return its index (0, 1, ...); node 0 is fixed by default (the
   * gauge) \throws std::invalid_argument for a non-finite or non-rigid pose
   */
  std::size_t addNode(const Eigen::Matrix4d& pose);

  /** \brief Add an edge (its measurement rotation is re-orthonormalised).
   * \throws std::invalid_argument for an unknown node, from == to, non-finite or
   * non-symmetric-positive-definite information, or a non-finite or non-rigid
   * measurement
   */
  void addEdge(const PoseGraphEdge& edge);

  /** \brief Hold a node at its pose (true) or let it move (false).
   * \throws std::out_of_range for an unknown node */
  void setFixed(std::size_t node, bool fixed = true);

  /** \brief True when the node is held fixed.
   * \throws std::out_of_range for an unknown node */
  bool isFixed(std::size_t node) const;

  /** \brief Number of nodes. */
  std::size_t numNodes() const
  {
    return poses_.size();
  }

  /** \brief Number of edges. */
  std::size_t numEdges() const
  {
    return edges_.size();
  }

  /** \brief T_world_node of node i.
   * \throws std::out_of_range for an unknown node */
  const Eigen::Matrix4d& getPose(std::size_t i) const;

  /** \brief The edges, in the order they were added. */
  const std::vector<PoseGraphEdge>& getEdges() const
  {
    return edges_;
  }

  /** \brief The norm of edge e's whitened residual L^T xi (information = L L^T) at the
   * current poses: sqrt(xi^T I xi), the residual the solver minimises (before the
   * robust loss). \throws std::out_of_range for an unknown edge */
  double whitenedResidualNorm(std::size_t e) const;

  /** \brief Minimise the sum of edge costs over the free nodes (Levenberg-Marquardt,
   * sparse normal Cholesky when Ceres has a sparse library, else dense QR), updating
   * the poses in place. When the solver fails or produces non-finite poses, the poses
   * are left as they were and converged is false. Nodes without edges do not move.
   * \throws std::invalid_argument for max_iterations < 1, threads < 1 or a
   * robust_scale that is not finite and > 0
   */
  PoseGraphSummary optimize(const PoseGraphOptions& options = {});

private:
  std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>> poses_;
  std::vector<char> fixed_;
  std::vector<PoseGraphEdge> edges_;
};

} // namespace mapping
} // namespace pcl_wgicp
