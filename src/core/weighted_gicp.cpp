// core::WeightedGicp: preparation of the two clouds, the Levenberg-Marquardt
// solve, the final Hessian and the implicit gradient, compiled once.
#include <pcl_wgicp/core/weighted_gicp.h>

#include <pcl_wgicp/common/spare_buffers.h>
#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/core/implicit_gradient.h>
#include <pcl_wgicp/core/se3.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace pcl_wgicp
{
namespace core
{
namespace
{

/** A number in %.3g for the messages. */
std::string
shortNumber(double value)
{
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.3g", value);
  return buffer;
}

/** The finite points of a state, in index order. */
std::vector<int>
finiteIndices(const CloudState& state)
{
  std::vector<int> out;
  for (std::size_t j = 0; j < state.points.size(); ++j)
    if (state.points[j].allFinite())
      out.push_back(static_cast<int>(j));
  return out;
}

/** Settings that no cloud can fix; empty when all are valid. */
std::string
checkSettings(const WeightedGicpSettings& s)
{
  if (!(s.rejection_ratio >= 0.0 && s.rejection_ratio < 1.0))
    return "the rejection ratio " + std::to_string(s.rejection_ratio)
           + " is outside [0, 1)";
  if (!(s.rejection_threshold >= 0.0 && s.rejection_threshold < 1.0))
    return "the rejection threshold " + std::to_string(s.rejection_threshold)
           + " is outside [0, 1)";
  if (!(s.motion_prior >= 0.0) || !std::isfinite(s.motion_prior))
    return "the motion prior weight must be finite and not negative";
  if (s.soft_correspondences < 1)
    return "the number of soft correspondences must be at least 1";
  if (!(s.tau > 0.0) || !std::isfinite(s.tau))
    return "the soft correspondence scale tau must be positive";
  if (!(s.max_correspondence_distance > 0.0))
    return "the maximum correspondence distance must be positive";
  return std::string();
}

} // namespace

int
WeightedGicp::effectiveThreads() const
{
  if (settings_.threads > 0)
    return static_cast<int>(settings_.threads);
#ifdef _OPENMP
  return omp_get_num_procs();
#else
  return 1;
#endif
}

void
WeightedGicp::swapSourceAndTarget()
{
  std::swap(source_, target_);
  last_status_ = LmStatus::numerical_failure;
  frozen_neighbours_.clear();
}

bool
WeightedGicp::prepareTarget(std::string& error)
{
  CloudState& t = target_;
  const std::size_t finite = t.finiteCount();
  if (finite == 0) {
    error = "the target cloud has no finite points";
    return false;
  }
  const int k = settings_.covariance_neighbours;
  if (k < 3 || static_cast<std::size_t>(k) > finite) {
    error = "k (setCorrespondenceRandomness) is " + std::to_string(k)
            + " but must be in [3, " + std::to_string(finite)
            + "], the number of finite target points";
    return false;
  }
  const bool custom_search = static_cast<bool>(external_.target_search);
  if (!t.checkTree("target", error))
    return false;
  if (!custom_search)
    t.ensureTree();
  const bool custom_covariances = static_cast<bool>(external_.target_covariances);
  if (custom_covariances
      && !externalCovariances(t, external_.target_covariances, error))
    return false;
  if (!t.updateWeights("target", error))
    return false;

  const std::vector<int> candidates = finiteIndices(t);
  t.active = rejectLowest(candidates,
                          t.weights,
                          settings_.rejection_ratio,
                          settings_.rejection_threshold,
                          kMaxAdaptiveRejection);
  t.is_active.assign(t.points.size(), 0);
  for (int j : t.active)
    t.is_active[j] = 1;
  // Rejected targets must not be found: a tree over the active ones only.
  if (!custom_search && t.active.size() != candidates.size()
      && (!t.active_tree || t.active_tree_key != t.active)) {
    KdTree::Points masked(
        t.points.size(),
        Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
    for (int j : t.active)
      masked[j] = t.points[j];
    auto tree = std::make_shared<KdTree>();
    tree->build(masked);
    t.active_tree = std::move(tree);
    t.active_tree_key = t.active;
  }
  // Covariances only for the targets that can be found (rejected ones never are).
  return custom_covariances
         || t.ensureActiveCovariances(
             "target", k, settings_.covariance_epsilon, effectiveThreads(), error);
}

bool
WeightedGicp::externalCovariances(CloudState& c,
                                  const std::function<bool(Matrix3dVector&)>& compute,
                                  std::string& error) const
{
  const char* which = &c == &source_ ? "source" : "target";
  if (c.covariances && !c.covariances->empty() && !c.covariances_partial)
    return c.checkCovariances(which, error);
  c.covariances = common::SpareBuffers<Matrix3dVector>::makeShared(c.points.size());
  c.covariances_partial = false;
  if (!compute(*c.covariances)) {
    c.covariances.reset();
    error
        = std::string("the ") + which + " search method found fewer than k neighbours";
    return false;
  }
  return true;
}

bool
WeightedGicp::prepareSource(const std::vector<int>& source_indices, std::string& error)
{
  CloudState& s = source_;
  const std::size_t finite = s.finiteCount();
  if (finite == 0) {
    error = "the source cloud has no finite points";
    return false;
  }
  const int k = settings_.covariance_neighbours;
  if (static_cast<std::size_t>(k) > finite) {
    error = "k (setCorrespondenceRandomness) is " + std::to_string(k)
            + " but the source cloud has only " + std::to_string(finite)
            + " finite points";
    return false;
  }
  if (!s.checkTree("source", error))
    return false;
  const bool custom_covariances = static_cast<bool>(external_.source_covariances);
  if (custom_covariances
      && !externalCovariances(s, external_.source_covariances, error))
    return false;
  if (!s.updateWeights("source", error))
    return false;

  std::vector<int> candidates;
  candidates.reserve(source_indices.size());
  for (const int index : source_indices) {
    if (index < 0 || static_cast<std::size_t>(index) >= s.points.size()) {
      error = "source index " + std::to_string(index) + " is outside the cloud";
      return false;
    }
    if (s.points[index].allFinite())
      candidates.push_back(index);
  }
  s.active = rejectLowest(candidates,
                          s.weights,
                          settings_.rejection_ratio,
                          settings_.rejection_threshold,
                          kMaxAdaptiveRejection);
  if (s.active.size() < static_cast<std::size_t>(settings_.min_correspondences)) {
    error = "only " + std::to_string(s.active.size())
            + " usable source points (at least "
            + std::to_string(settings_.min_correspondences) + " are needed)";
    return false;
  }
  // Covariances only for the source points that take part.
  return custom_covariances
         || s.ensureActiveCovariances(
             "source", k, settings_.covariance_epsilon, effectiveThreads(), error);
}

NeighbourSearch
WeightedGicp::targetSearch() const
{
  if (external_.target_search)
    return external_.target_search(target_.is_active);
  return kdTreeSearch(target_.searchTree());
}

FactorInput
WeightedGicp::factorInput() const
{
  FactorInput in;
  in.source_points = &source_.points;
  in.source_covariances = source_.covariances.get();
  in.source_weights = &source_.weights;
  in.active_source = &source_.active;
  in.target_points = &target_.points;
  in.target_covariances = target_.covariances.get();
  in.target_weights = &target_.weights;
  return in;
}

FactorSettings
WeightedGicp::factorSettings() const
{
  FactorSettings s;
  s.num_neighbours = settings_.soft_correspondences;
  s.tau = settings_.tau;
  s.max_sq_distance
      = settings_.max_correspondence_distance * settings_.max_correspondence_distance;
  s.threads = effectiveThreads();
  return s;
}

WeightedGicpResult
WeightedGicp::align(const Eigen::Matrix4d& guess,
                    const std::vector<int>& source_indices)
{
  WeightedGicpResult result;
  last_status_ = LmStatus::numerical_failure;
  frozen_neighbours_.clear();
  source_.active.clear();
  target_.active.clear();
  if (!guess.allFinite()) {
    result.error = "the initial guess is not finite";
    return result;
  }
  result.error = checkSettings(settings_);
  if (!result.error.empty())
    return result;
  if (target_.points.empty()) {
    result.error = "the target cloud is empty";
    return result;
  }
  if (source_.points.empty()) {
    result.error = "the source cloud is empty";
    return result;
  }
  if (!prepareTarget(result.error) || !prepareSource(source_indices, result.error))
    return result;

  WgicpFactor factor(factorInput(), targetSearch(), factorSettings());
  LmSettings lm;
  lm.max_iterations = settings_.max_iterations;
  lm.max_inner_iterations = std::max(1, settings_.max_inner_iterations);
  lm.rotation_epsilon = settings_.rotation_epsilon;
  lm.translation_epsilon = settings_.translation_epsilon;
  lm.min_pairs = std::max(1, settings_.min_correspondences);
  lm.prior_weight = settings_.motion_prior;
  lm.prior_mean = guess;
  prior_on_ = settings_.motion_prior > 0.0;
  const LmResult lm_result = solveLevenbergMarquardt(factor, guess, lm);

  result.iterations = lm_result.iterations;
  result.status = lm_result.status;
  result.transformation = lm_result.transformation;
  if (lm_result.status == LmStatus::too_few_correspondences
      || lm_result.status == LmStatus::numerical_failure
      || !lm_result.transformation.allFinite()) {
    result.error = toString(lm_result.status);
    return result;
  }
  if (lm_result.neighbours_frozen && lm_result.status == LmStatus::converged) {
    // Converged on a frozen set; if a fresh search at the optimum finds the
    // same sets, it is a fixed point of the algorithm after all.
    WgicpFactor fresh(factorInput(), targetSearch(), factorSettings());
    fresh.linearize(lm_result.transformation);
    if (fresh.neighbourSignature() != factor.neighbourSignature()) {
      result.neighbours_frozen = true;
      frozen_neighbours_ = factor.frozenNeighbours();
    }
  }
  result.hessian = lm_result.last_system.H;
  // M of the last linearisation (first neighbour for soft correspondences).
  result.mahalanobis.assign(source_.points.size(), Eigen::Matrix3d::Identity());
  const int kd = factor.neighboursPerSource();
  for (std::size_t s = 0; s < source_.active.size(); ++s) {
    const FactorPair& pair = factor.pairs()[s * kd];
    if (pair.target >= 0)
      result.mahalanobis[source_.active[s]] = pair.mahalanobis;
  }
  last_status_ = lm_result.status;
  return result;
}

bool
WeightedGicp::implicitGradient(
    const Eigen::Matrix4d& T_final,
    std::string& why,
    const std::function<void(const ImplicitPoseGradient&, const Eigen::Matrix4d&)>& use)
{
  gradient_step_norm_ = std::numeric_limits<double>::infinity();
  gradient_reciprocal_condition_ = 0.0;
  if (last_status_ != LmStatus::converged) {
    why = std::string("align() was not called or did not converge (")
          + toString(last_status_) + ")";
    return false;
  }
  if (prior_on_) {
    why = "the pose was estimated with a motion prior (setMotionPrior); implicit "
          "gradients are of the data's fixed point only: align with a prior weight of "
          "0";
    return false;
  }
  const std::size_t n = source_.points.size(), m = target_.points.size();
  if (source_.dirty || target_.dirty || !source_.covariances
      || source_.covariances->size() != n || !target_.covariances
      || target_.covariances->size() != m || source_.weights.size() != n
      || target_.weights.size() != m || source_.active.empty()) {
    why = "the clouds or covariances changed since align(); align again";
    return false;
  }
  // T* in double, re-orthonormalised (a float T* is rigid to ~1e-7 only).
  Eigen::Matrix4d T = T_final;
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  if (!T.allFinite() || R.determinant() <= 0.0
      || (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff()
             > 1e-5) {
    why = "the final transformation is not a finite rigid transform";
    return false;
  }
  T.topLeftCorner<3, 3>() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.row(3) << 0.0, 0.0, 0.0, 1.0;

  const FactorInput input = factorInput();
  const FactorSettings settings = factorSettings();
  WgicpFactor factor(input, targetSearch(), settings);
  if (!frozen_neighbours_.empty())
    factor.freezeNeighbours(frozen_neighbours_);
  const LinearSystem sys = factor.linearize(T);
  if (sys.num_pairs < std::max(1, settings_.min_correspondences)) {
    why = "too few correspondences at the final transformation ("
          + std::to_string(sys.num_pairs) + ")";
    return false;
  }
  const ImplicitPoseGradient gradient(input, factor.pairs(), settings, T);
  gradient_step_norm_ = gradient.fixedPointStep();
  gradient_reciprocal_condition_ = gradient.reciprocalCondition();
  switch (gradient.status()) {
  case GradientStatus::ok:
    break;
  case GradientStatus::not_converged:
    why = "not converged tightly enough: the Gauss-Newton step at the final "
          "transformation is "
          + shortNumber(gradient.fixedPointStep()) + " > "
          + shortNumber(kMaxFixedPointStep)
          + " (lower setTransformationEpsilon and setRotationEpsilon)";
    return false;
  case GradientStatus::ill_conditioned:
    why = "ill-conditioned problem: reciprocal condition of the fixed-point Jacobian "
          + shortNumber(gradient.reciprocalCondition()) + " < "
          + shortNumber(kMinReciprocalCondition)
          + " (the pose is not observable in some direction)";
    return false;
  case GradientStatus::invalid_input:
    why = toString(gradient.status());
    return false;
  }
  use(gradient, T);
  return true;
}

double
WeightedGicp::fitnessScore(const KdTree::Points& source_points,
                           const Eigen::Matrix4f& T,
                           double max_range)
{
  const KdTree& tree = target_.ensureTree();
  double fitness = 0.0;
  std::size_t nr = 0;
  for (const Eigen::Vector3f& p : source_points) {
    if (!p.allFinite())
      continue;
    const Eigen::Vector3f q = T.topLeftCorner<3, 3>() * p + T.topRightCorner<3, 1>();
    int idx;
    float sq;
    if (tree.knn(q, 1, &idx, &sq) == 1 && sq <= max_range) {
      // pcl::Registration compares the squared distance with max_range; so do we.
      fitness += sq;
      ++nr;
    }
  }
  return nr > 0 ? fitness / static_cast<double>(nr)
                : std::numeric_limits<double>::max();
}

} // namespace core
} // namespace pcl_wgicp
