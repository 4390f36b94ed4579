/**
 * The registration's view of one point cloud, PCL-free: float points, the
 * kd-tree, the GICP covariances, the weights and the points that take part.
 *
 * core::WeightedGicp holds one for the source and one for the target and
 * treats them alike; swapping the two (WeightedGicp::swapSourceAndTarget) hands
 * the previous source, with its tree and covariances, over as the next target.
 * The tree and the covariances are shared pointers, so a caller that already
 * built them (PointWeightEstimation) can pass them in instead of having them
 * computed twice.
 */
#pragma once

#include <pcl_wgicp/core/kdtree.h>
#include <pcl_wgicp/core/types.h>

#include <Eigen/Core>

#include <memory>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

/** \brief One cloud's registration state. The arrays are indexed like the
 * cloud; invalid points are NaN in `points` and never used. */
struct CloudState {
  /** \brief All points of the cloud, NaN for non-finite ones. */
  KdTree::Points points;
  /** \brief The `weight` field of the point type, one per point (empty: the
   * type has none, weight 1). Used when no explicit weights are given. */
  std::vector<double> field_weights;
  /** \brief Explicit weights in [0, 1], one per point (null: field or 1). */
  std::shared_ptr<const std::vector<float>> user_weights;
  /** \brief kd-tree over all finite points (null: built when needed). */
  std::shared_ptr<const KdTree> tree;
  /** \brief Regularised GICP covariances, one per point (null or empty:
   * computed when needed). */
  std::shared_ptr<Matrix3dVector> covariances;
  /** \brief True when `covariances` were allocated by the registration and hold
   * entries only for the points that have taken part so far (the others are
   * core::uncomputedCovariance(), computed when a later alignment needs them). False
   * for covariances handed in, which must be finite wherever a point takes part. */
  bool covariances_partial = false;

  /** \brief Effective weights of the last preparation (explicit, else field, else 1).
   */
  std::vector<double> weights;
  /** \brief Indices of the points that take part (finite, selected, not rejected). */
  std::vector<int> active;
  /** \brief 1 for the active points, indexed like the cloud (target only). */
  std::vector<char> is_active;
  /** \brief kd-tree over the active points when rejection dropped some (target only).
   */
  std::shared_ptr<const KdTree> active_tree;
  /** \brief The active set active_tree was built for. */
  std::vector<int> active_tree_key;

  /** \brief True when `points` no longer describe the cloud (a new cloud was set). */
  bool dirty = true;
  /** \brief How many kd-trees this state has built over its points (for tests). */
  int tree_builds = 0;

  /** \brief Forget everything derived from the cloud and from the user: a new
   * cloud is coming (its points are read at the next preparation). */
  void reset();

  /** \brief Take the points of a (new) cloud; keeps trees and covariances
   * handed in since reset(), clears the active tree. */
  void assign(KdTree::Points new_points, std::vector<double> new_field_weights);

  /** \brief Number of finite points. */
  std::size_t finiteCount() const;

  /** \brief The kd-tree over all finite points, built on first use. */
  const KdTree& ensureTree();

  /** \brief Check a tree handed in (sizes match the finite points). */
  bool checkTree(const char* which, std::string& error) const;

  /** \brief Effective weights: explicit, else the field, else 1; checks that
   * the weights of finite points are in [0, 1]. */
  bool updateWeights(const char* which, std::string& error);

  /** \brief Check user-given covariances: one per point, finite where the point is
   * (only at the listed points when `only` is given). */
  bool checkCovariances(const char* which,
                        std::string& error,
                        const std::vector<int>* only = nullptr) const;

  /** \brief Covariances for the active points: handed-in ones are checked there
   * (the entries of points that take no part are never read); else the
   * missing entries of the active points are computed (k neighbours over the whole
   * tree), the rest stay uncomputed. */
  bool ensureActiveCovariances(
      const char* which, int k, double epsilon, int threads, std::string& error);

  /** \brief The tree over the active points: active_tree when rejection
   * dropped some, else the full tree. */
  const KdTree& searchTree() const;
};

/** \brief How many of n candidates rejectLowest drops when `below` of them are weighted
 * below the threshold: max(floor(ratio * n), min(below, floor(max_fraction * n))). */
std::size_t
rejectionCount(std::size_t n, std::size_t below, double ratio, double max_fraction);

/** \brief Drop the lowest-weighted candidates (ties: lower index first): floor(ratio
 * * n) of them, or the candidates weighted below threshold when there are more of
 * those (at most floor(max_fraction * n)); the kept indices stay in their original
 * order. */
std::vector<int> rejectLowest(const std::vector<int>& candidates,
                              const std::vector<double>& weights,
                              double ratio,
                              double threshold = 0.0,
                              double max_fraction = 1.0);

} // namespace core
} // namespace pcl_wgicp
