// The weighted GICP objective: neighbour search, omega, M, the Gauss-Newton
// system and the cost (core/wgicp_factor.h).
#include <pcl_wgicp/core/wgicp_factor.h>

#include <pcl_wgicp/common/spare_buffers.h>
#include <pcl_wgicp/core/parallel_reduce.h>
#include <pcl_wgicp/core/se3.h>

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace pcl_wgicp
{
namespace core
{

NeighbourSearch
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

WgicpFactor::WgicpFactor(const FactorInput& input,
                         NeighbourSearch search,
                         const FactorSettings& settings)
    : in_(input), search_(std::move(search)), settings_(settings)
{
  kd_ = std::max(1, settings_.num_neighbours);
  const std::size_t slots = in_.active_source->size() * static_cast<std::size_t>(kd_);
  pairs_ = common::SpareBuffers<std::vector<FactorPair>>::take(slots);
  pairs_.assign(slots, FactorPair());
}

WgicpFactor::~WgicpFactor()
{
  common::SpareBuffers<std::vector<FactorPair>>::keep(std::move(pairs_));
}

LinearSystem
WgicpFactor::linearize(const Eigen::Matrix4d& T)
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

double
WgicpFactor::evaluate(const Eigen::Matrix4d& T) const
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

std::uint64_t
WgicpFactor::neighbourSignature() const
{
  std::uint64_t h = 14695981039346656037ull;
  for (const FactorPair& pr : pairs_) {
    h ^= static_cast<std::uint64_t>(static_cast<std::uint32_t>(pr.target));
    h *= 1099511628211ull;
  }
  return h;
}

void
WgicpFactor::freezeNeighbours()
{
  frozen_.resize(pairs_.size());
  for (std::size_t k = 0; k < pairs_.size(); ++k)
    frozen_[k] = pairs_[k].target;
}

void
WgicpFactor::freezeNeighbours(std::vector<int> targets)
{
  if (targets.size() == pairs_.size())
    frozen_ = std::move(targets);
}

void
WgicpFactor::linearizeSource(int s,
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
  int found = 0;
  if (frozen_.empty()) {
    found = search_(i,
                    p.cast<float>(),
                    kd_,
                    static_cast<float>(settings_.max_sq_distance),
                    idx,
                    sq);
  } else {
    for (int m = 0; m < kd_; ++m)
      if (frozen_[static_cast<std::size_t>(s) * kd_ + m] >= 0)
        idx[found++] = frozen_[static_cast<std::size_t>(s) * kd_ + m];
  }
  if (found <= 0)
    return;

  // omega: w^B for hard correspondences, the softmax over the neighbours for soft.
  if (kd_ == 1) {
    logits[0] = (*in_.target_weights)[idx[0]];
  } else {
    double max_logit = -std::numeric_limits<double>::infinity();
    for (int m = 0; m < found; ++m) {
      const Eigen::Vector3d d = (*in_.target_points)[idx[m]].cast<double>() - p;
      const double rho = std::sqrt(d.squaredNorm() + settings_.delta * settings_.delta);
      const double wb
          = std::max((*in_.target_weights)[idx[m]], kSoftmaxMinTargetWeight);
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

} // namespace core
} // namespace pcl_wgicp
