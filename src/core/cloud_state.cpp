// core::CloudState: one cloud's points, tree, covariances, weights and active set.
#include <pcl_wgicp/core/cloud_state.h>

#include <pcl_wgicp/common/spare_buffers.h>
#include <pcl_wgicp/core/covariance.h>

#include <algorithm>
#include <cmath>
#include <numeric>

namespace pcl_wgicp
{
namespace core
{

void
CloudState::reset()
{
  points.clear();
  field_weights.clear();
  user_weights.reset();
  tree.reset();
  covariances.reset();
  covariances_partial = false;
  weights.clear();
  active.clear();
  is_active.clear();
  active_tree.reset();
  active_tree_key.clear();
  dirty = true;
}

void
CloudState::assign(KdTree::Points new_points, std::vector<double> new_field_weights)
{
  points = std::move(new_points);
  field_weights = std::move(new_field_weights);
  active_tree.reset();
  active_tree_key.clear();
  dirty = false;
}

std::size_t
CloudState::finiteCount() const
{
  return static_cast<std::size_t>(
      std::count_if(points.begin(), points.end(), [](const Eigen::Vector3f& p) {
        return p.allFinite();
      }));
}

const KdTree&
CloudState::ensureTree()
{
  if (!tree) {
    auto built = std::make_shared<KdTree>();
    built->build(points);
    tree = std::move(built);
    ++tree_builds;
  }
  return *tree;
}

bool
CloudState::checkTree(const char* which, std::string& error) const
{
  if (tree && tree->size() != finiteCount()) {
    error = std::string("the ") + which + " search tree holds "
            + std::to_string(tree->size()) + " points but the cloud has "
            + std::to_string(finiteCount()) + " finite points";
    return false;
  }
  return true;
}

bool
CloudState::updateWeights(const char* which, std::string& error)
{
  const std::size_t n = points.size();
  if (user_weights && user_weights->size() != n) {
    error = std::string(which) + " weights have " + std::to_string(user_weights->size())
            + " entries for a cloud of " + std::to_string(n) + " points";
    return false;
  }
  weights.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    weights[i] = user_weights ? static_cast<double>((*user_weights)[i])
                              : (field_weights.empty() ? 1.0 : field_weights[i]);
    if (!points[i].allFinite())
      continue; // the weight of an invalid point is never used (NaN is expected there)
    if (!std::isfinite(weights[i]) || weights[i] < 0.0 || weights[i] > 1.0) {
      error = std::string(which) + " weight of point " + std::to_string(i) + " is "
              + std::to_string(weights[i]) + ": weights must be finite and in [0, 1]";
      return false;
    }
  }
  return true;
}

bool
CloudState::checkCovariances(const char* which,
                             std::string& error,
                             const std::vector<int>* only) const
{
  if (covariances->size() != points.size()) {
    error = std::string(which) + " covariances have "
            + std::to_string(covariances->size()) + " entries for a cloud of "
            + std::to_string(points.size()) + " points";
    return false;
  }
  const auto bad = [&](std::size_t i) {
    if (!points[i].allFinite() || (*covariances)[i].allFinite())
      return false;
    error = std::string(which) + " covariance of point " + std::to_string(i)
            + " is not finite";
    return true;
  };
  if (only) {
    for (const int i : *only)
      if (bad(static_cast<std::size_t>(i)))
        return false;
  } else {
    for (std::size_t i = 0; i < points.size(); ++i)
      if (bad(i))
        return false;
  }
  return true;
}

bool
CloudState::ensureActiveCovariances(
    const char* which, int k, double epsilon, int threads, std::string& error)
{
  if (covariances && !covariances->empty() && !covariances_partial)
    return checkCovariances(which, error, &active);
  if (!covariances || covariances->size() != points.size()) {
    covariances = common::SpareBuffers<Matrix3dVector>::makeShared(points.size());
    covariances->resize(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) // identity for invalid points, as
      (*covariances)[i] = points[i].allFinite()     // computeCovariances gives them
                              ? uncomputedCovariance()
                              : Eigen::Matrix3d::Identity();
    covariances_partial = true;
  }
  if (!computeMissingCovariances(
          ensureTree(), points, active, k, epsilon, threads, *covariances)) {
    covariances.reset();
    covariances_partial = false;
    error = std::string(which) + " cloud: fewer than k = " + std::to_string(k)
            + " points for a covariance";
    return false;
  }
  return true;
}

const KdTree&
CloudState::searchTree() const
{
  return active_tree && active_tree_key == active ? *active_tree : *tree;
}

std::size_t
rejectionCount(std::size_t n, std::size_t below, double ratio, double max_fraction)
{
  const double count = static_cast<double>(n);
  const std::size_t fixed = static_cast<std::size_t>(std::floor(ratio * count));
  const std::size_t cap = static_cast<std::size_t>(std::floor(max_fraction * count));
  return std::max(fixed, std::min(below, cap));
}

std::vector<int>
rejectLowest(const std::vector<int>& candidates,
             const std::vector<double>& weights,
             double ratio,
             double threshold,
             double max_fraction)
{
  std::size_t below = 0;
  if (threshold > 0.0)
    for (const int i : candidates)
      below += weights[i] < threshold ? 1 : 0;
  const std::size_t drop
      = rejectionCount(candidates.size(), below, ratio, max_fraction);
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

} // namespace core
} // namespace pcl_wgicp
