/**
 * Template bodies of WeightedGeneralizedIterativeClosestPoint: the PCL glue
 * around core/ (cached point arrays, trees, covariances, weights, rejection)
 * and the call into the Levenberg-Marquardt solver.
 */
#pragma once

#include <pcl_wgicp/wgicp.h>

#include <pcl/common/point_tests.h>
#include <pcl/common/transforms.h>
#include <pcl/console/print.h>
#include <pcl/impl/pcl_base.hpp>
#include <pcl/kdtree/impl/kdtree_flann.hpp>
#include <pcl/search/impl/kdtree.hpp>
#include <pcl/search/impl/search.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <string>
#include <type_traits>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace pcl_wgicp {
namespace detail {

/** True when the point type has a field named `weight`. */
template <typename PointT>
constexpr bool
hasWeightField()
{
  return pcl::traits::has_field<PointT, pcl::fields::weight>::value;
}

/** The value of the `weight` field of a point. */
template <typename PointT>
double
weightField(const PointT& point)
{
  if constexpr (hasWeightField<PointT>()) {
    using FieldT = typename pcl::traits::datatype<PointT, pcl::fields::weight>::type;
    FieldT value;
    std::memcpy(&value,
                reinterpret_cast<const std::uint8_t*>(&point) +
                    pcl::traits::offset<PointT, pcl::fields::weight>::value,
                sizeof(FieldT));
    return static_cast<double>(value);
  }
  else {
    (void)point;
    return 1.0;
  }
}

/** The weights of a PointWeight cloud as a shared vector (null for a null cloud). */
inline std::shared_ptr<const std::vector<float>>
weightValues(const pcl::PointCloud<PointWeight>::ConstPtr& cloud)
{
  if (!cloud)
    return nullptr;
  auto values = std::make_shared<std::vector<float>>(cloud->size());
  for (std::size_t i = 0; i < cloud->size(); ++i)
    (*values)[i] = (*cloud)[i].weight;
  return values;
}

/** Cloud -> float xyz array, NaN for non-finite points. */
template <typename PointT>
void
toPoints(const pcl::PointCloud<PointT>& cloud, core::KdTree::Points& points)
{
  points.resize(cloud.size());
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const PointT& p = cloud[i];
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
      points[i] = Eigen::Vector3f(p.x, p.y, p.z);
    else
      points[i] = Eigen::Vector3f(nan, nan, nan);
  }
}

inline std::size_t
countFinite(const core::KdTree::Points& points)
{
  return static_cast<std::size_t>(std::count_if(
      points.begin(), points.end(), [](const Eigen::Vector3f& p) { return p.allFinite(); }));
}

/** Effective per-point weights: explicit, else the `weight` field, else 1.
 * Checks the weights of finite points are in [0, 1]. */
template <typename PointT>
bool
effectiveWeights(const pcl::PointCloud<PointT>& cloud,
                 const core::KdTree::Points& points,
                 const std::shared_ptr<const std::vector<float>>& user,
                 const char* which,
                 std::vector<double>& weights,
                 std::string& error)
{
  const std::size_t n = cloud.size();
  if (user && user->size() != n) {
    error = std::string(which) + " weights have " + std::to_string(user->size()) +
            " entries for a cloud of " + std::to_string(n) + " points";
    return false;
  }
  weights.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    weights[i] = user ? static_cast<double>((*user)[i]) : weightField(cloud[i]);
    if (!points[i].allFinite())
      continue; // the weight of an invalid point is never used (NaN is expected there)
    if (!std::isfinite(weights[i]) || weights[i] < 0.0 || weights[i] > 1.0) {
      error = std::string(which) + " weight of point " + std::to_string(i) + " is " +
              std::to_string(weights[i]) + ": weights must be finite and in [0, 1]";
      return false;
    }
  }
  return true;
}

/** Drop floor(ratio * n) lowest-weighted candidates (ties: lower index first);
 * the kept indices stay in their original order. */
inline std::vector<int>
rejectLowest(const std::vector<int>& candidates, const std::vector<double>& weights, double ratio)
{
  const std::size_t drop =
      static_cast<std::size_t>(std::floor(ratio * static_cast<double>(candidates.size())));
  if (drop == 0)
    return candidates;
  std::vector<int> order(candidates.size());
  std::iota(order.begin(), order.end(), 0);
  auto lower = [&](int a, int b) {
    const double wa = weights[candidates[a]], wb = weights[candidates[b]];
    return wa < wb || (wa == wb && candidates[a] < candidates[b]);
  };
  std::nth_element(order.begin(), order.begin() + drop, order.end(), lower);
  std::vector<char> dropped(candidates.size(), 0);
  for (std::size_t k = 0; k < drop; ++k)
    dropped[order[k]] = 1;
  std::vector<int> kept;
  kept.reserve(candidates.size() - drop);
  for (std::size_t k = 0; k < candidates.size(); ++k)
    if (!dropped[k])
      kept.push_back(candidates[k]);
  return kept;
}

/** Covariances through a pcl::search tree (the user's search method). */
template <typename PointT>
bool
covariancesWithPclTree(const pcl::PointCloud<PointT>& cloud,
                       const core::KdTree::Points& points,
                       pcl::search::KdTree<PointT>& tree,
                       int k,
                       double epsilon,
                       core::Matrix3dVector& covariances)
{
  covariances.assign(cloud.size(), Eigen::Matrix3d::Identity());
  pcl::Indices idx;
  std::vector<float> sq;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (!points[i].allFinite())
      continue;
    if (tree.nearestKSearch(cloud[i], k, idx, sq) < k)
      return false;
    const core::NeighbourhoodEigen e =
        core::decomposeCovariance(core::sampleCovariance(points, idx.data(), k));
    covariances[i] = core::regularizedCovariance(e.normal, epsilon);
  }
  return true;
}

/** Checks user-given covariances: one per point, finite where the point is. */
inline bool
checkCovariances(const core::Matrix3dVector& covariances,
                 const core::KdTree::Points& points,
                 const char* which,
                 std::string& error)
{
  if (covariances.size() != points.size()) {
    error = std::string(which) + " covariances have " + std::to_string(covariances.size()) +
            " entries for a cloud of " + std::to_string(points.size()) + " points";
    return false;
  }
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (points[i].allFinite() && !covariances[i].allFinite()) {
      error = std::string(which) + " covariance of point " + std::to_string(i) +
              " is not finite";
      return false;
    }
  }
  return true;
}

} // namespace detail

template <typename PointSource, typename PointTarget, typename Scalar>
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::
    WeightedGeneralizedIterativeClosestPoint()
: default_target_tree_(new LazyKdTree<PointTarget>)
, default_source_tree_(new LazyKdTree<PointSource>)
{
  min_number_correspondences_ = 4;
  reg_name_ = "WeightedGeneralizedIterativeClosestPoint";
  max_iterations_ = 200;
  transformation_epsilon_ = 5e-4;
  corr_dist_threshold_ = 5.;
  tree_ = default_target_tree_;
  tree_reciprocal_ = default_source_tree_;
}

template <typename PointSource, typename PointTarget, typename Scalar>
void
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::setInputSource(
    const PointCloudSourceConstPtr& cloud)
{
  if (!cloud) {
    PCL_ERROR("[pcl_wgicp::%s::setInputSource] Null point cloud given!\n",
              getClassName().c_str());
    return;
  }
  if (cloud->empty()) {
    // Unlike pcl::Registration, keep it: align() then fails explicitly instead
    // of silently aligning a previous cloud.
    PCL_ERROR("[pcl_wgicp::%s::setInputSource] Invalid or empty point cloud dataset given!\n",
              getClassName().c_str());
    pcl::PCLBase<PointSource>::setInputCloud(cloud);
  }
  else {
    Base::setInputSource(cloud);
  }
  input_covariances_.reset();
  source_weights_user_.reset();
  source_dirty_ = true;
}

template <typename PointSource, typename PointTarget, typename Scalar>
void
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::setInputTarget(
    const PointCloudTargetConstPtr& target)
{
  if (!target) {
    PCL_ERROR("[pcl_wgicp::%s::setInputTarget] Null point cloud given!\n",
              getClassName().c_str());
    return;
  }
  if (target->empty()) {
    PCL_ERROR("[pcl_wgicp::%s::setInputTarget] Invalid or empty point cloud dataset given!\n",
              getClassName().c_str());
    target_ = target;
    this->target_cloud_updated_ = true;
  }
  else {
    Base::setInputTarget(target);
  }
  target_covariances_.reset();
  target_weights_user_.reset();
  target_dirty_ = true;
}

template <typename PointSource, typename PointTarget, typename Scalar>
void
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::setSourceWeights(
    const WeightCloud::ConstPtr& weights)
{
  source_weights_user_ = detail::weightValues(weights);
}

template <typename PointSource, typename PointTarget, typename Scalar>
void
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::setSourceWeights(
    std::vector<float> weights)
{
  source_weights_user_ = std::make_shared<const std::vector<float>>(std::move(weights));
}

template <typename PointSource, typename PointTarget, typename Scalar>
void
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::setTargetWeights(
    const WeightCloud::ConstPtr& weights)
{
  target_weights_user_ = detail::weightValues(weights);
}

template <typename PointSource, typename PointTarget, typename Scalar>
void
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::setTargetWeights(
    std::vector<float> weights)
{
  target_weights_user_ = std::make_shared<const std::vector<float>>(std::move(weights));
}

template <typename PointSource, typename PointTarget, typename Scalar>
int
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::effectiveThreads()
    const
{
  if (threads_ > 0)
    return static_cast<int>(threads_);
#ifdef _OPENMP
  return omp_get_num_procs();
#else
  return 1;
#endif
}

template <typename PointSource, typename PointTarget, typename Scalar>
bool
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::prepareTarget(
    std::string& error)
{
  if (!target_ || target_->empty()) {
    error = "the target cloud is empty";
    return false;
  }
  if (target_dirty_) {
    detail::toPoints(*target_, target_points_);
    target_tree_.reset();
    target_active_tree_.reset();
    target_active_key_.clear();
    target_dirty_ = false;
  }
  const std::size_t finite = detail::countFinite(target_points_);
  if (finite == 0) {
    error = "the target cloud has no finite points";
    return false;
  }
  if (k_correspondences_ < 3 || static_cast<std::size_t>(k_correspondences_) > finite) {
    error = "k (setCorrespondenceRandomness) is " + std::to_string(k_correspondences_) +
            " but must be in [3, " + std::to_string(finite) +
            "], the number of finite target points";
    return false;
  }
  const bool custom_tree = tree_ != default_target_tree_;
  if (!custom_tree && !target_tree_) {
    target_tree_ = std::make_unique<core::KdTree>();
    target_tree_->build(target_points_);
  }
  if (target_covariances_ && !target_covariances_->empty()) {
    if (!detail::checkCovariances(*target_covariances_, target_points_, "target", error))
      return false;
  }
  else {
    target_covariances_.reset(new MatricesVector);
    const bool ok = custom_tree ? detail::covariancesWithPclTree(*target_,
                                                                 target_points_,
                                                                 *tree_,
                                                                 k_correspondences_,
                                                                 gicp_epsilon_,
                                                                 *target_covariances_)
                                : core::computeCovariances(*target_tree_,
                                                           target_points_,
                                                           k_correspondences_,
                                                           gicp_epsilon_,
                                                           effectiveThreads(),
                                                           *target_covariances_);
    if (!ok) {
      target_covariances_.reset();
      error = "the target search method found fewer than k neighbours";
      return false;
    }
  }
  if (!detail::effectiveWeights(
          *target_, target_points_, target_weights_user_, "target", target_weights_, error))
    return false;

  std::vector<int> candidates;
  candidates.reserve(finite);
  for (std::size_t j = 0; j < target_points_.size(); ++j)
    if (target_points_[j].allFinite())
      candidates.push_back(static_cast<int>(j));
  active_target_ = detail::rejectLowest(candidates, target_weights_, rejection_ratio_);
  target_is_active_.assign(target_points_.size(), 0);
  for (int j : active_target_)
    target_is_active_[j] = 1;

  if (!custom_tree && active_target_.size() != candidates.size() &&
      (!target_active_tree_ || target_active_key_ != active_target_)) {
    core::KdTree::Points masked(target_points_.size(),
                                Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
    for (int j : active_target_)
      masked[j] = target_points_[j];
    target_active_tree_ = std::make_unique<core::KdTree>();
    target_active_tree_->build(masked);
    target_active_key_ = active_target_;
  }
  return true;
}

template <typename PointSource, typename PointTarget, typename Scalar>
bool
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::prepareSource(
    std::string& error)
{
  if (!input_ || input_->empty()) {
    error = "the source cloud is empty";
    return false;
  }
  if (source_dirty_) {
    detail::toPoints(*input_, source_points_);
    source_tree_.reset();
    source_dirty_ = false;
  }
  const std::size_t finite = detail::countFinite(source_points_);
  if (finite == 0) {
    error = "the source cloud has no finite points";
    return false;
  }
  if (static_cast<std::size_t>(k_correspondences_) > finite) {
    error = "k (setCorrespondenceRandomness) is " + std::to_string(k_correspondences_) +
            " but the source cloud has only " + std::to_string(finite) + " finite points";
    return false;
  }
  const bool custom_tree = tree_reciprocal_ != default_source_tree_;
  if (input_covariances_ && !input_covariances_->empty()) {
    if (!detail::checkCovariances(*input_covariances_, source_points_, "source", error))
      return false;
  }
  else {
    input_covariances_.reset(new MatricesVector);
    bool ok = false;
    if (custom_tree) {
      ok = detail::covariancesWithPclTree(*input_,
                                          source_points_,
                                          *tree_reciprocal_,
                                          k_correspondences_,
                                          gicp_epsilon_,
                                          *input_covariances_);
    }
    else {
      if (!source_tree_) {
        source_tree_ = std::make_unique<core::KdTree>();
        source_tree_->build(source_points_);
      }
      ok = core::computeCovariances(*source_tree_,
                                    source_points_,
                                    k_correspondences_,
                                    gicp_epsilon_,
                                    effectiveThreads(),
                                    *input_covariances_);
    }
    if (!ok) {
      input_covariances_.reset();
      error = "the source search method found fewer than k neighbours";
      return false;
    }
  }
  if (!detail::effectiveWeights(
          *input_, source_points_, source_weights_user_, "source", source_weights_, error))
    return false;

  std::vector<int> candidates;
  candidates.reserve(indices_->size());
  for (const auto index : *indices_) {
    if (index < 0 || static_cast<std::size_t>(index) >= source_points_.size()) {
      error = "source index " + std::to_string(index) + " is outside the cloud";
      return false;
    }
    if (source_points_[index].allFinite())
      candidates.push_back(static_cast<int>(index));
  }
  active_source_ = detail::rejectLowest(candidates, source_weights_, rejection_ratio_);
  if (active_source_.size() < static_cast<std::size_t>(min_number_correspondences_)) {
    error = "only " + std::to_string(active_source_.size()) +
            " usable source points (at least " + std::to_string(min_number_correspondences_) +
            " are needed)";
    return false;
  }
  return true;
}

template <typename PointSource, typename PointTarget, typename Scalar>
core::NeighbourSearch
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::makeTargetSearch()
    const
{
  if (tree_ == default_target_tree_) {
    const core::KdTree& tree = target_active_tree_ && target_active_key_ == active_target_
                                   ? *target_active_tree_
                                   : *target_tree_;
    return core::kdTreeSearch(tree);
  }
  // The user's pcl::search tree: query more neighbours when rejected targets
  // have to be skipped.
  const InputKdTree* tree = tree_.get();
  const std::vector<char>* active = &target_is_active_;
  const std::size_t target_size = target_->size();
  return [tree, active, target_size](int,
                                     const Eigen::Vector3f& q,
                                     int k,
                                     float max_sq,
                                     int* idx,
                                     float* sq) -> int {
    PointTarget query;
    query.x = q.x();
    query.y = q.y();
    query.z = q.z();
    pcl::Indices found_idx;
    std::vector<float> found_sq;
    int want = k;
    while (true) {
      const int found = tree->nearestKSearch(query, want, found_idx, found_sq);
      int count = 0;
      for (int m = 0; m < found && count < k; ++m) {
        if (!(found_sq[m] < max_sq))
          break;
        if (!(*active)[found_idx[m]])
          continue;
        idx[count] = found_idx[m];
        sq[count] = found_sq[m];
        ++count;
      }
      const bool exhausted = found < want || static_cast<std::size_t>(want) >= target_size ||
                             (found > 0 && !(found_sq[found - 1] < max_sq));
      if (count == k || exhausted)
        return count;
      want = static_cast<int>(std::min<std::size_t>(target_size, 2 * static_cast<std::size_t>(want)));
    }
  };
}

template <typename PointSource, typename PointTarget, typename Scalar>
core::FactorInput
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::factorInput() const
{
  core::FactorInput in;
  in.source_points = &source_points_;
  in.source_covariances = input_covariances_.get();
  in.source_weights = &source_weights_;
  in.active_source = &active_source_;
  in.target_points = &target_points_;
  in.target_covariances = target_covariances_.get();
  in.target_weights = &target_weights_;
  return in;
}

template <typename PointSource, typename PointTarget, typename Scalar>
core::FactorSettings
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::factorSettings()
    const
{
  core::FactorSettings s;
  s.num_neighbours = k_soft_;
  s.tau = tau_;
  s.max_sq_distance = corr_dist_threshold_ * corr_dist_threshold_;
  s.threads = effectiveThreads();
  return s;
}

template <typename PointSource, typename PointTarget, typename Scalar>
void
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::fail(
    PointCloudSource& output, const Matrix4& guess, const char* reason)
{
  PCL_ERROR("[pcl_wgicp::%s::align] %s\n", getClassName().c_str(), reason);
  converged_ = false;
  final_transformation_ = guess.allFinite() ? guess : Matrix4::Identity();
  transformation_ = previous_transformation_ = Matrix4::Identity();
  if (input_ && !input_->empty())
    pcl::transformPointCloud(*input_, output, final_transformation_);
}

template <typename PointSource, typename PointTarget, typename Scalar>
void
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::
    computeTransformation(PointCloudSource& output, const Matrix4& guess)
{
  nr_iterations_ = 0;
  converged_ = false;
  solver_status_ = core::LmStatus::numerical_failure;
  final_hessian_.setZero();
  mahalanobis_.assign(indices_ ? indices_->size() : 0, Eigen::Matrix3d::Identity());
  active_source_.clear();
  active_target_.clear();

  if (!guess.allFinite())
    return fail(output, guess, "the initial guess is not finite");
  if (!(rejection_ratio_ >= 0.0 && rejection_ratio_ < 1.0))
    return fail(output, guess, ("the rejection ratio " + std::to_string(rejection_ratio_) +
                                " is outside [0, 1)").c_str());
  if (k_soft_ < 1)
    return fail(output, guess, "the number of soft correspondences must be at least 1");
  if (!(tau_ > 0.0) || !std::isfinite(tau_))
    return fail(output, guess, "the soft correspondence scale tau must be positive");
  if (!(corr_dist_threshold_ > 0.0))
    return fail(output, guess, "the maximum correspondence distance must be positive");

  // Hands the source to a user's source search method (a lazy no-op for ours).
  Registration::initComputeReciprocal();
  std::string error;
  if (!prepareTarget(error) || !prepareSource(error))
    return fail(output, guess, error.c_str());

  core::WgicpFactor factor(factorInput(), makeTargetSearch(), factorSettings());
  core::LmSettings lm;
  lm.max_iterations = max_iterations_;
  lm.max_inner_iterations = std::max(1, max_inner_iterations_);
  lm.rotation_epsilon = rotation_epsilon_;
  lm.translation_epsilon = transformation_epsilon_;
  lm.min_pairs = std::max(1, static_cast<int>(min_number_correspondences_));
  const core::LmResult result =
      core::solveLevenbergMarquardt(factor, guess.template cast<double>(), lm);

  nr_iterations_ = result.iterations;
  solver_status_ = result.status;
  if (result.status == core::LmStatus::too_few_correspondences ||
      result.status == core::LmStatus::numerical_failure || !result.transformation.allFinite())
    return fail(output, guess, core::toString(result.status));

  final_hessian_ = result.last_system.H;
  // Mahalanobis matrices of the last linearisation, by position in the indices
  // (first neighbour for soft correspondences).
  {
    std::vector<int> position(source_points_.size(), -1);
    for (std::size_t k = 0; k < indices_->size(); ++k)
      position[(*indices_)[k]] = static_cast<int>(k);
    const int kd = factor.neighboursPerSource();
    for (std::size_t s = 0; s < active_source_.size(); ++s) {
      const core::FactorPair& pair = factor.pairs()[s * kd];
      if (pair.target >= 0)
        mahalanobis_[position[active_source_[s]]] = pair.mahalanobis;
    }
  }

  final_transformation_ = result.transformation.template cast<Scalar>();
  transformation_ = (result.transformation * guess.template cast<double>().inverse())
                        .template cast<Scalar>();
  previous_transformation_ = transformation_;
  converged_ = result.status == core::LmStatus::converged;
  if (!converged_)
    PCL_DEBUG("[pcl_wgicp::%s::align] %s after %d iterations\n",
              getClassName().c_str(),
              core::toString(result.status),
              nr_iterations_);
  pcl::transformPointCloud(*input_, output, final_transformation_);
}

template <typename PointSource, typename PointTarget, typename Scalar>
double
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::getFitnessScore(
    double max_range)
{
  if (!input_ || input_->empty() || !target_ || target_->empty())
    return std::numeric_limits<double>::max();
  if (target_dirty_ || (!target_tree_ && tree_ == default_target_tree_)) {
    if (target_dirty_) {
      detail::toPoints(*target_, target_points_);
      target_tree_.reset();
      target_active_tree_.reset();
      target_active_key_.clear();
      target_dirty_ = false;
    }
    target_tree_ = std::make_unique<core::KdTree>();
    target_tree_->build(target_points_);
  }
  if (tree_ != default_target_tree_)
    return Registration::getFitnessScore(max_range);

  const Eigen::Matrix4f T = final_transformation_.template cast<float>();
  double fitness = 0.0;
  std::size_t nr = 0;
  for (const auto& p : *input_) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      continue;
    const Eigen::Vector3f q = T.topLeftCorner<3, 3>() * Eigen::Vector3f(p.x, p.y, p.z) +
                              T.topRightCorner<3, 1>();
    int idx;
    float sq;
    if (target_tree_->knn(q, 1, &idx, &sq) == 1 && sq <= max_range) {
      // pcl::Registration compares the squared distance with max_range; so do we.
      fitness += sq;
      ++nr;
    }
  }
  return nr > 0 ? fitness / static_cast<double>(nr) : std::numeric_limits<double>::max();
}

template <typename PointSource, typename PointTarget, typename Scalar>
void
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::
    estimateRigidTransformationBFGS(const PointCloudSource& cloud_src,
                                    const pcl::Indices& indices_src,
                                    const PointCloudTarget& cloud_tgt,
                                    const pcl::Indices& indices_tgt,
                                    Matrix4& transformation_matrix)
{
  if (indices_src.size() != indices_tgt.size() || indices_src.size() < 4) {
    PCL_ERROR("[pcl_wgicp::%s::estimateRigidTransformationBFGS] Need at least 4 "
              "correspondences and as many source as target indices (%zu vs %zu)\n",
              getClassName().c_str(),
              indices_src.size(),
              indices_tgt.size());
    return;
  }
  if (!input_covariances_ || input_covariances_->size() != cloud_src.size() ||
      !target_covariances_ || target_covariances_->size() != cloud_tgt.size()) {
    PCL_ERROR("[pcl_wgicp::%s::estimateRigidTransformationBFGS] Covariances matching "
              "both clouds are needed: call align() first or set them\n",
              getClassName().c_str());
    return;
  }
  core::KdTree::Points src, tgt;
  detail::toPoints(cloud_src, src);
  detail::toPoints(cloud_tgt, tgt);
  std::vector<int> active;
  std::vector<int> target_of(src.size(), -1);
  for (std::size_t k = 0; k < indices_src.size(); ++k) {
    const int i = indices_src[k], j = indices_tgt[k];
    if (i < 0 || j < 0 || static_cast<std::size_t>(i) >= src.size() ||
        static_cast<std::size_t>(j) >= tgt.size() || !src[i].allFinite() || !tgt[j].allFinite())
      continue;
    if (target_of[i] < 0)
      active.push_back(i);
    target_of[i] = j;
  }
  const std::vector<double> wa(src.size(), 1.0), wb(tgt.size(), 1.0);
  core::FactorInput in;
  in.source_points = &src;
  in.source_covariances = input_covariances_.get();
  in.source_weights = &wa;
  in.active_source = &active;
  in.target_points = &tgt;
  in.target_covariances = target_covariances_.get();
  in.target_weights = &wb;
  // Fixed correspondences: the "search" returns the given partner of each source.
  const core::NeighbourSearch fixed =
      [&target_of](int source, const Eigen::Vector3f&, int, float, int* idx, float* sq) {
        idx[0] = target_of[source];
        sq[0] = 0.0f;
        return 1;
      };
  core::FactorSettings settings;
  settings.max_sq_distance = std::numeric_limits<double>::infinity();
  settings.threads = 1;
  core::WgicpFactor factor(in, fixed, settings);
  core::LmSettings lm;
  lm.max_iterations = std::max(1, max_inner_iterations_);
  lm.rotation_epsilon = 1e-10;
  lm.translation_epsilon = 1e-10;
  const core::LmResult result =
      core::solveLevenbergMarquardt(factor, transformation_matrix.template cast<double>(), lm);
  if (result.transformation.allFinite() && result.status != core::LmStatus::numerical_failure)
    transformation_matrix = result.transformation.template cast<Scalar>();
}

template <typename PointSource, typename PointTarget, typename Scalar>
void
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::computeRDerivative(
    const Vector6d& x, const Eigen::Matrix3d& dCost_dR_T, Vector6d& g) const
{
  // R = Rz(x[5]) Ry(x[4]) Rx(x[3]), as pcl::GICP's applyState.
  const Eigen::Matrix3d Rx = Eigen::AngleAxisd(x[3], Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d Ry = Eigen::AngleAxisd(x[4], Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(x[5], Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d dR_droll = Rz * Ry * Rx * core::skew(Eigen::Vector3d::UnitX());
  const Eigen::Matrix3d dR_dpitch = Rz * Ry * core::skew(Eigen::Vector3d::UnitY()) * Rx;
  const Eigen::Matrix3d dR_dyaw = core::skew(Eigen::Vector3d::UnitZ()) * Rz * Ry * Rx;
  // dCost = trace(dCost/dR^T * dR)
  g[3] = (dCost_dR_T * dR_droll).trace();
  g[4] = (dCost_dR_T * dR_dpitch).trace();
  g[5] = (dCost_dR_T * dR_dyaw).trace();
}

} // namespace pcl_wgicp
