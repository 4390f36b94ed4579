// Loop verification (mapping/loop_verifier.h).

#include <pcl_wgicp/mapping/loop_verifier.h>

#include <pcl_wgicp/core/kdtree.h>
#include <pcl_wgicp/wgicp.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <stdexcept>

namespace pcl_wgicp
{
namespace mapping
{

struct LoopVerifier::Impl {
  LoopClosureOptions options;
  WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZI, pcl::PointXYZI> registration;
  core::Matrix6d hessian = core::Matrix6d::Zero();
};

LoopVerifier::LoopVerifier(const LoopClosureOptions& o,
                           int threads,
                           int covariance_neighbours)
    : impl_(new Impl)
{
  if (!(o.max_descriptor_distance > 0.0) || o.candidates < 1 || o.submap_keyframes < 0
      || !(o.coarse_correspondence_distance > 0.0)
      || !(o.fine_correspondence_distance > 0.0) || !(o.inlier_distance > 0.0)
      || !(o.min_overlap >= 0.0 && o.min_overlap <= 1.0)
      || !(o.min_translation_information >= 0.0) || !(o.max_correction_absolute >= 0.0)
      || !(o.max_correction_ratio >= 0.0) || !(o.max_search_radius >= 0.0)
      || threads < 0 || covariance_neighbours < 3)
    throw std::invalid_argument(
        "LoopClosureOptions: descriptor distance > 0, candidates >= 1, submap "
        "keyframes >= 0, correspondence and inlier distances > 0, overlap in [0, 1] "
        "and non-negative bounds are required");
  impl_->options = o;
  auto& reg = impl_->registration;
  reg.setNumberOfThreads(static_cast<unsigned int>(threads));
  reg.setCorrespondenceRandomness(covariance_neighbours);
  reg.setMaximumIterations(64);
}

LoopVerifier::~LoopVerifier() = default;

const core::Matrix6d&
LoopVerifier::getHessian() const
{
  return impl_->hessian;
}

LoopRecord
LoopVerifier::verify(const Cloud::ConstPtr& query,
                     const Cloud::ConstPtr& submap,
                     const Guesses& guesses,
                     double path_length)
{
  if (guesses.empty())
    throw std::invalid_argument("LoopVerifier::verify: no guess");
  if (!query || query->empty() || !submap || submap->empty())
    throw std::invalid_argument("LoopVerifier::verify: empty cloud");
  const LoopClosureOptions& o = impl_->options;
  auto& reg = impl_->registration;
  LoopRecord loop;
  loop.allowed_correction
      = o.max_correction_absolute + o.max_correction_ratio * std::max(path_length, 0.0);

  core::KdTree::Points target_points;
  target_points.reserve(submap->size());
  for (const auto& p : *submap)
    target_points.emplace_back(p.x, p.y, p.z);
  core::KdTree tree;
  tree.build(target_points);

  reg.setInputTarget(submap);
  reg.setInputSource(query);
  Cloud aligned;
  double best_overlap = -1.0;
  core::Matrix6d best_hessian = core::Matrix6d::Zero();
  std::size_t best_active = 0;
  const float max_sq = static_cast<float>(o.inlier_distance * o.inlier_distance);
  for (const Eigen::Matrix4d& guess : guesses) {
    reg.setMaxCorrespondenceDistance(o.coarse_correspondence_distance);
    reg.align(aligned, guess.cast<float>());
    const Eigen::Matrix4f coarse = reg.getFinalTransformation();
    reg.setMaxCorrespondenceDistance(o.fine_correspondence_distance);
    reg.align(aligned, coarse);
    const Eigen::Matrix4d T = reg.getFinalTransformation().cast<double>();
    if (!T.allFinite())
      continue;
    std::size_t inliers = 0, valid = 0;
    const Eigen::Matrix3f R = T.topLeftCorner<3, 3>().cast<float>();
    const Eigen::Vector3f t = T.topRightCorner<3, 1>().cast<float>();
    for (const auto& p : *query) {
      const Eigen::Vector3f q = R * p.getVector3fMap() + t;
      if (!q.allFinite())
        continue;
      ++valid;
      int index;
      float sq;
      inliers += tree.nearest(q, max_sq, index, sq) ? 1 : 0;
    }
    const double overlap
        = valid > 0 ? static_cast<double>(inliers) / static_cast<double>(valid) : 0.0;
    if (overlap > best_overlap) {
      best_overlap = overlap;
      loop.converged = reg.hasConverged();
      loop.relative = T;
      best_hessian = reg.getFinalHessian();
      best_active = reg.getActiveSourceIndices().size();
    }
    if (loop.converged && best_overlap >= o.min_overlap)
      break; // the remaining guesses could only raise the overlap further
  }
  impl_->hessian = best_hessian;
  loop.overlap = std::max(best_overlap, 0.0);
  if (best_active > 0 && best_hessian.allFinite()) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(
        best_hessian.bottomRightCorner<3, 3>());
    loop.translation_information
        = eig.eigenvalues()(0) / static_cast<double>(best_active);
  }
  loop.correction
      = (loop.relative.topRightCorner<3, 1>() - guesses.front().topRightCorner<3, 1>())
            .norm();
  if (!loop.converged)
    loop.reason = "verification did not converge";
  else if (loop.overlap < o.min_overlap)
    loop.reason = "overlap too small";
  else if (!(loop.translation_information >= o.min_translation_information))
    loop.reason = "translation weakly constrained";
  else if (!(loop.correction <= loop.allowed_correction))
    loop.reason = "correction larger than the odometry can drift";
  loop.accepted = loop.reason.empty();
  return loop;
}

} // namespace mapping
} // namespace pcl_wgicp
