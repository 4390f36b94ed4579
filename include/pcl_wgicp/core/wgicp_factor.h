/**
 * The weighted GICP objective (docs/ARCHITECTURE.md §4), PCL-free.
 *
 *   E(T) = sum_i w^A_i sum_{j in N_i} omega_ij d_ij^T M_ij d_ij,
 *   d_ij = b_j - (R a_i + t),  M_ij = (C^B_j + R C^A_i R^T)^-1.
 *
 * Hard correspondences (k_d = 1): N_i = {nearest target}, omega = w^B_j.
 * Soft (k_d >= 2): N_i = the k_d nearest targets, omega_ij = softmax_j(-rho_ij /
 * (tau w^B_j)) with rho_ij = sqrt(|d_ij|^2 + delta^2).
 * Pairs farther than the maximum correspondence distance are dropped.
 *
 * linearize(T) searches the neighbours at T, evaluates omega and M there and
 * caches them; the Gauss-Newton system uses the left perturbation
 * T <- Exp(xi) T, xi = (omega, v), for which d(d_ij)/d(xi) = J_i = [[p_i]x, -I].
 * evaluate(T) re-evaluates E at a trial pose with the cached neighbours,
 * omega and M, which is what the Levenberg-Marquardt trial steps need.
 * After freezeNeighbours(), linearize(T) keeps the neighbour sets instead of
 * searching (the solver's answer to cycling correspondences, core/lm_solver.h).
 * The bodies are in src/core/wgicp_factor.cpp.
 */
#pragma once

#include <pcl_wgicp/core/kdtree.h>
#include <pcl_wgicp/core/types.h>

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

/** \brief Up to k targets strictly closer than sqrt(max_sq_dist) to q (the
 * transformed source point `source`), nearest first. Writes target indices and
 * squared distances, returns how many were found. */
using NeighbourSearch = std::function<int(int source,
                                          const Eigen::Vector3f& q,
                                          int k,
                                          float max_sq_dist,
                                          int* indices,
                                          float* sq_dists)>;

/** \brief Neighbour search through one of our kd-trees (kept by reference). */
NeighbourSearch kdTreeSearch(const KdTree& tree);

/** \brief The weight below which the factor clamps w^B inside the softmax;
 * below it the softmax does not depend on w^B. */
constexpr double kSoftmaxMinTargetWeight = 1e-6;

/** \brief Parameters of the objective. */
struct FactorSettings {
  int num_neighbours = 1;        ///< k_d: 1 = hard GICP correspondences, >= 2 soft
  double tau = 1.0;              ///< softmax temperature in metres
  double delta = 1e-3;           ///< smoothing of rho in metres
  double max_sq_distance = 25.0; ///< squared maximum correspondence distance, m^2
  int threads = 1;               ///< threads (results do not depend on it)
};

/** \brief Gauss-Newton system: H = sum w J^T M J, g = sum w J^T M d, cost E. */
struct LinearSystem {
  Matrix6d H = Matrix6d::Zero();
  Vector6d g = Vector6d::Zero();
  double cost = 0.0;
  int num_pairs = 0;

  LinearSystem& operator+=(const LinearSystem& o)
  {
    H += o.H;
    g += o.g;
    cost += o.cost;
    num_pairs += o.num_pairs;
    return *this;
  }
};

/** \brief One (source, target) term of the objective, cached at linearisation. */
struct FactorPair {
  int target = -1;    ///< target index, -1 for an empty slot
  double omega = 0.0; ///< softmax weight (k_d >= 2) or w^B_j (k_d = 1)
  Eigen::Matrix3d mahalanobis = Eigen::Matrix3d::Zero(); ///< M_ij
};

/** \brief Read-only view of the two clouds the objective is built from. All
 * per-point arrays are indexed like the clouds; only the listed active source
 * points take part. */
struct FactorInput {
  const KdTree::Points* source_points = nullptr;
  const Matrix3dVector* source_covariances = nullptr;
  const std::vector<double>* source_weights = nullptr;
  const std::vector<int>* active_source = nullptr;
  const KdTree::Points* target_points = nullptr;
  const Matrix3dVector* target_covariances = nullptr;
  const std::vector<double>* target_weights = nullptr;
};

class WgicpFactor
{
public:
  WgicpFactor(const FactorInput& input,
              NeighbourSearch search,
              const FactorSettings& settings);

  /** \brief Leaves the correspondence slots to the next factor on this thread
   * (common/spare_buffers.h). */
  ~WgicpFactor();
  WgicpFactor(const WgicpFactor&) = default;
  WgicpFactor(WgicpFactor&&) = default;
  WgicpFactor& operator=(const WgicpFactor&) = default;
  WgicpFactor& operator=(WgicpFactor&&) = default;

  /** \brief Search neighbours at T, evaluate omega and M there, cache them and
   * return the Gauss-Newton system at T. */
  LinearSystem linearize(const Eigen::Matrix4d& T);

  /** \brief E(T) with the neighbours, omega and M cached by the last linearize(). */
  double evaluate(const Eigen::Matrix4d& T) const;

  /** \brief A hash (FNV-1a) of the neighbour sets the last linearize() found:
   * equal sets give equal signatures. */
  std::uint64_t neighbourSignature() const;

  /** \brief From now on linearize() keeps the neighbour sets of the last
   * linearize() instead of searching; omega, M and d are still evaluated at
   * each pose. LM freezes them when the correspondences cycle. */
  void freezeNeighbours();

  /** \brief Freeze given neighbour sets (slots as pairs(), -1 empty), e.g. the
   * frozenNeighbours() of an earlier factor on the same input; ignored when
   * their number does not match. */
  void freezeNeighbours(std::vector<int> targets);

  /** \brief The frozen neighbour sets (empty unless frozen). */
  const std::vector<int>& frozenNeighbours() const
  {
    return frozen_;
  }

  bool neighboursFrozen() const
  {
    return !frozen_.empty();
  }

  /** \brief Cached pairs: slots [s * k_d, (s + 1) * k_d) belong to active source s. */
  const std::vector<FactorPair>& pairs() const
  {
    return pairs_;
  }

  int neighboursPerSource() const
  {
    return kd_;
  }

  const FactorSettings& settings() const
  {
    return settings_;
  }

private:
  void linearizeSource(int s,
                       const Eigen::Matrix3d& R,
                       const Eigen::Vector3d& t,
                       int* idx,
                       float* sq,
                       double* logits,
                       LinearSystem& acc);

  FactorInput in_;
  NeighbourSearch search_;
  FactorSettings settings_;
  int kd_ = 1;
  std::vector<FactorPair> pairs_;
  std::vector<int> frozen_; ///< frozen neighbour sets, slots as pairs_; empty: search
};

} // namespace core
} // namespace pcl_wgicp
