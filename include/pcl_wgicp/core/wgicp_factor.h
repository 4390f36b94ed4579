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
 */
#pragma once

#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/core/kdtree.h>
#include <pcl_wgicp/core/parallel_reduce.h>
#include <pcl_wgicp/core/se3.h>

#include <Eigen/Core>

#include <cmath>
#include <functional>
#include <limits>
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

/** \brief Neighbour search through one of our kd-trees. */
inline NeighbourSearch
kdTreeSearch(const KdTree& tree)
{
  return
      [&tree](int, const Eigen::Vector3f& q, int k, float max_sq, int* idx, float* sq)
          -> int {
        if (k == 1)
          return tree.nearest(q, max_sq, idx[0], sq[0]) ? 1 : 0;
        int found = tree.knn(q, k, idx, sq);
        while (found > 0 && !(sq[found - 1] < max_sq))
          --found;
        return found;
      };
}

/** \brief Parameters of the objective. */
struct FactorSettings {
  int num_neighbours = 1;        ///< k_d: 1 = hard GICP correspondences, >= 2 soft
  double tau = 1.0;              ///< softmax temperature in metres
  double delta = 1e-3;           ///< smoothing of rho in metres
  double max_sq_distance = 25.0; ///< squared maximum correspondence distance, m^2
  int threads = 1;               ///< OpenMP threads (results do not depend on it)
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
              const FactorSettings& settings)
      : in_(input), search_(std::move(search)), settings_(settings)
  {
    kd_ = std::max(1, settings_.num_neighbours);
    pairs_.assign(in_.active_source->size() * static_cast<std::size_t>(kd_),
                  FactorPair());
  }

  /** \brief Search neighbours at T, evaluate omega and M there, cache them and
   * return the Gauss-Newton system at T. */
  LinearSystem linearize(const Eigen::Matrix4d& T)
  {
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = T.topRightCorner<3, 1>();
    const int n = static_cast<int>(in_.active_source->size());
    auto block = [&](int begin, int end, LinearSystem& acc) {
      std::vector<int> idx(kd_);
      std::vector<float> sq(kd_);
      std::vector<double> logits(kd_);
      for (int s = begin; s < end; ++s)
        linearizeSource(s, R, t, idx.data(), sq.data(), logits.data(), acc);
    };
    return deterministicReduce(n, settings_.threads, LinearSystem(), block);
  }

  /** \brief E(T) with the neighbours, omega and M cached by the last linearize(). */
  double evaluate(const Eigen::Matrix4d& T) const
  {
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = T.topRightCorner<3, 1>();
    const int n = static_cast<int>(in_.active_source->size());
    auto block = [&](int begin, int end, double& acc) {
      for (int s = begin; s < end; ++s) {
        const int i = (*in_.active_source)[s];
        const Eigen::Vector3d p = R * (*in_.source_points)[i].cast<double>() + t;
        const double wa = (*in_.source_weights)[i];
        for (int m = 0; m < kd_; ++m) {
          const FactorPair& pr = pairs_[static_cast<std::size_t>(s) * kd_ + m];
          if (pr.target < 0)
            continue;
          const Eigen::Vector3d d = (*in_.target_points)[pr.target].cast<double>() - p;
          acc += wa * pr.omega * d.dot(pr.mahalanobis * d);
        }
      }
    };
    return deterministicReduce(n, settings_.threads, 0.0, block);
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
                       LinearSystem& acc)
  {
    const int i = (*in_.active_source)[s];
    FactorPair* slots = &pairs_[static_cast<std::size_t>(s) * kd_];
    for (int m = 0; m < kd_; ++m)
      slots[m].target = -1;
    const Eigen::Vector3d a = (*in_.source_points)[i].cast<double>();
    const Eigen::Vector3d p = R * a + t;
    const int found = search_(i,
                              p.cast<float>(),
                              kd_,
                              static_cast<float>(settings_.max_sq_distance),
                              idx,
                              sq);
    if (found <= 0)
      return;

    // omega: w^B for hard correspondences, the softmax over the neighbours for soft.
    if (kd_ == 1) {
      logits[0] = (*in_.target_weights)[idx[0]];
    } else {
      double max_logit = -std::numeric_limits<double>::infinity();
      for (int m = 0; m < found; ++m) {
        const Eigen::Vector3d d = (*in_.target_points)[idx[m]].cast<double>() - p;
        const double rho
            = std::sqrt(d.squaredNorm() + settings_.delta * settings_.delta);
        const double wb = std::max((*in_.target_weights)[idx[m]], kMinTargetWeight);
        logits[m] = -rho / (settings_.tau * wb);
        max_logit = std::max(max_logit, logits[m]);
      }
      double sum = 0.0;
      for (int m = 0; m < found; ++m) {
        logits[m] = std::exp(logits[m] - max_logit);
        sum += logits[m];
      }
      for (int m = 0; m < found; ++m)
        logits[m] /= sum;
    }

    const double wa = (*in_.source_weights)[i];
    const Eigen::Matrix3d RCR = R * (*in_.source_covariances)[i] * R.transpose();
    Eigen::Matrix<double, 3, 6> J;
    J.leftCols<3>() = skew(p);
    J.rightCols<3>() = -Eigen::Matrix3d::Identity();
    for (int m = 0; m < found; ++m) {
      FactorPair& pr = slots[m];
      pr.target = idx[m];
      pr.omega = logits[m];
      pr.mahalanobis = ((*in_.target_covariances)[idx[m]] + RCR).inverse();
      const double w = wa * pr.omega;
      if (w == 0.0)
        continue;
      const Eigen::Vector3d d = (*in_.target_points)[idx[m]].cast<double>() - p;
      const Eigen::Matrix<double, 3, 6> MJ = pr.mahalanobis * J;
      const Eigen::Vector3d Md = pr.mahalanobis * d;
      acc.H.noalias() += w * J.transpose() * MJ;
      acc.g.noalias() += w * J.transpose() * Md;
      acc.cost += w * d.dot(Md);
      ++acc.num_pairs;
    }
  }

  static constexpr double kMinTargetWeight = 1e-6;

  FactorInput in_;
  NeighbourSearch search_;
  FactorSettings settings_;
  int kd_ = 1;
  std::vector<FactorPair> pairs_;
};

} // namespace core
} // namespace pcl_wgicp
