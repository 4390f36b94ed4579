/**
 * Template bodies of WeightedGeneralizedIterativeClosestPoint: the PCL adapter
 * around core::WeightedGicp (cloud -> core arrays, the `weight` field, PCL's
 * settings, search methods and error conventions). Included by wgicp.h only
 * for PCL_NO_PRECOMPILE and the library's instantiation units; include it
 * yourself for a point type the library is not pre-compiled for.
 */
#pragma once

#include <pcl_wgicp/wgicp.h>

#include <pcl/common/point_tests.h>
#include <pcl/common/transforms.h>
#include <pcl/console/print.h>
#include <pcl_wgicp/impl/wgicp_pcl.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <type_traits>

namespace pcl_wgicp
{

#define PCL_WGICP_TEMPLATE                                                             \
  template <typename PointSource, typename PointTarget, typename Scalar>
#define PCL_WGICP_CLASS                                                                \
  WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>

PCL_WGICP_TEMPLATE
PCL_WGICP_CLASS::WeightedGeneralizedIterativeClosestPoint()
    : default_target_tree_(new LazyKdTree<PointTarget>),
      default_source_tree_(new LazyKdTree<PointSource>)
{
  min_number_correspondences_ = 4;
  reg_name_ = "WeightedGeneralizedIterativeClosestPoint";
  max_iterations_ = 200;
  transformation_epsilon_ = 5e-4;
  corr_dist_threshold_ = 5.;
  tree_ = default_target_tree_;
  tree_reciprocal_ = default_source_tree_;
}

PCL_WGICP_TEMPLATE PCL_WGICP_CLASS::~WeightedGeneralizedIterativeClosestPoint()
    = default;

PCL_WGICP_TEMPLATE void
PCL_WGICP_CLASS::setInputSource(const PointCloudSourceConstPtr& cloud)
{
  if (!cloud) {
    PCL_ERROR("[pcl_wgicp::%s::setInputSource] Null point cloud given!\n",
              getClassName().c_str());
    return;
  }
  if (cloud->empty()) {
    // Unlike pcl::Registration, keep it: align() then fails explicitly instead
    // of silently aligning a previous cloud.
    PCL_ERROR(
        "[pcl_wgicp::%s::setInputSource] Invalid or empty point cloud dataset given!\n",
        getClassName().c_str());
    pcl::PCLBase<PointSource>::setInputCloud(cloud);
  } else
    Base::setInputSource(cloud);
  core_.source().reset();
}

PCL_WGICP_TEMPLATE void
PCL_WGICP_CLASS::setInputTarget(const PointCloudTargetConstPtr& target)
{
  if (!target) {
    PCL_ERROR("[pcl_wgicp::%s::setInputTarget] Null point cloud given!\n",
              getClassName().c_str());
    return;
  }
  if (target->empty()) {
    PCL_ERROR(
        "[pcl_wgicp::%s::setInputTarget] Invalid or empty point cloud dataset given!\n",
        getClassName().c_str());
    target_ = target;
    this->target_cloud_updated_ = true;
  } else
    Base::setInputTarget(target);
  core_.target().reset();
}

PCL_WGICP_TEMPLATE void
PCL_WGICP_CLASS::swapSourceAndTarget()
{
  if constexpr (!std::is_same<PointSource, PointTarget>::value) {
    PCL_ERROR("[pcl_wgicp::%s::swapSourceAndTarget] needs the same source and target "
              "point type\n",
              getClassName().c_str());
  } else {
    if (!input_ || input_->empty() || !target_ || target_->empty()) {
      PCL_ERROR("[pcl_wgicp::%s::swapSourceAndTarget] both clouds must be set\n",
                getClassName().c_str());
      return;
    }
    const PointCloudSourceConstPtr old_source = input_;
    const PointCloudTargetConstPtr old_target = target_;
    // PCL's bookkeeping without our resets: the core states move with the clouds.
    Base::setInputSource(old_target);
    Base::setInputTarget(old_source);
    core_.swapSourceAndTarget();
    converged_ = false;
    solver_status_ = core::LmStatus::numerical_failure;
  }
}

PCL_WGICP_TEMPLATE void
PCL_WGICP_CLASS::setSourceWeights(const WeightCloud::ConstPtr& weights)
{
  core_.source().user_weights = detail::weightValues(weights);
}

PCL_WGICP_TEMPLATE void
PCL_WGICP_CLASS::setSourceWeights(std::vector<float> weights)
{
  core_.source().user_weights
      = std::make_shared<const std::vector<float>>(std::move(weights));
}

PCL_WGICP_TEMPLATE void
PCL_WGICP_CLASS::setTargetWeights(const WeightCloud::ConstPtr& weights)
{
  core_.target().user_weights = detail::weightValues(weights);
}

PCL_WGICP_TEMPLATE void
PCL_WGICP_CLASS::setTargetWeights(std::vector<float> weights)
{
  core_.target().user_weights
      = std::make_shared<const std::vector<float>>(std::move(weights));
}

PCL_WGICP_TEMPLATE void
PCL_WGICP_CLASS::syncCore()
{
  detail::syncState(core_.source(), input_.get());
  detail::syncState(core_.target(), target_.get());
  core::WeightedGicpSettings& s = core_.settings();
  s.max_iterations = max_iterations_;
  s.translation_epsilon = transformation_epsilon_;
  s.max_correspondence_distance = corr_dist_threshold_;
  s.min_correspondences = min_number_correspondences_;
  core_.setExternalSearch(externalSearch());
}

PCL_WGICP_TEMPLATE core::ExternalSearch
PCL_WGICP_CLASS::externalSearch() const
{
  core::ExternalSearch search;
  const int k = core_.settings().covariance_neighbours;
  const double eps = core_.settings().covariance_epsilon;
  if (tree_ != default_target_tree_) {
    search.target_covariances = [this, k, eps](core::Matrix3dVector& cov) {
      return detail::covariancesWithPclTree(
          *target_, core_.target().points, *tree_, k, eps, cov);
    };
    search.target_search = [this](const std::vector<char>& active) {
      return detail::pclTreeSearch<PointTarget>(tree_.get(), &active, target_->size());
    };
  }
  if (tree_reciprocal_ != default_source_tree_)
    search.source_covariances = [this, k, eps](core::Matrix3dVector& cov) {
      return detail::covariancesWithPclTree(
          *input_, core_.source().points, *tree_reciprocal_, k, eps, cov);
    };
  return search;
}

PCL_WGICP_TEMPLATE void
PCL_WGICP_CLASS::fail(PointCloudSource& output,
                      const Matrix4& guess,
                      const char* reason)
{
  PCL_ERROR("[pcl_wgicp::%s::align] %s\n", getClassName().c_str(), reason);
  converged_ = false;
  final_transformation_ = guess.allFinite() ? guess : Matrix4::Identity();
  transformation_ = previous_transformation_ = Matrix4::Identity();
  if (input_ && !input_->empty())
    pcl::transformPointCloud(*input_, output, final_transformation_);
}

PCL_WGICP_TEMPLATE void
PCL_WGICP_CLASS::computeTransformation(PointCloudSource& output, const Matrix4& guess)
{
  nr_iterations_ = 0;
  converged_ = false;
  final_hessian_.setZero();
  mahalanobis_.assign(indices_ ? indices_->size() : 0, Eigen::Matrix3d::Identity());
  // Hands the source to a user's source search method (a lazy no-op for ours).
  Registration::initComputeReciprocal();
  syncCore();
  const core::WeightedGicpResult r
      = core_.align(guess.template cast<double>(), *indices_);
  nr_iterations_ = r.iterations;
  solver_status_ = r.status;
  neighbours_frozen_ = r.neighbours_frozen;
  if (!r.error.empty())
    return fail(output, guess, r.error.c_str());

  final_hessian_ = r.hessian;
  for (std::size_t k = 0; k < indices_->size(); ++k) // by position in the indices
    mahalanobis_[k] = r.mahalanobis[(*indices_)[k]];
  final_transformation_ = r.transformation.template cast<Scalar>();
  transformation_ = (r.transformation * guess.template cast<double>().inverse())
                        .template cast<Scalar>();
  previous_transformation_ = transformation_;
  converged_ = r.status == core::LmStatus::converged;
  if (!converged_)
    PCL_DEBUG("[pcl_wgicp::%s::align] %s after %d iterations\n",
              getClassName().c_str(),
              core::toString(r.status),
              nr_iterations_);
  pcl::transformPointCloud(*input_, output, final_transformation_);
}

PCL_WGICP_TEMPLATE double
PCL_WGICP_CLASS::getFitnessScore(double max_range)
{
  if (!input_ || input_->empty() || !target_ || target_->empty())
    return std::numeric_limits<double>::max();
  if (tree_ != default_target_tree_)
    return Registration::getFitnessScore(max_range);
  detail::syncState(core_.target(), target_.get());
  core::KdTree::Points source;
  detail::toPoints(*input_, source);
  return core_.fitnessScore(
      source, final_transformation_.template cast<float>(), max_range);
}

PCL_WGICP_TEMPLATE void
PCL_WGICP_CLASS::estimateRigidTransformationBFGS(const PointCloudSource& cloud_src,
                                                 const pcl::Indices& indices_src,
                                                 const PointCloudTarget& cloud_tgt,
                                                 const pcl::Indices& indices_tgt,
                                                 Matrix4& transformation_matrix)
{
  const auto& src_cov = core_.source().covariances;
  const auto& tgt_cov = core_.target().covariances;
  if (indices_src.size() != indices_tgt.size() || indices_src.size() < 4) {
    PCL_ERROR("[pcl_wgicp::%s::estimateRigidTransformationBFGS] Need at least 4 "
              "correspondences and as many source as target indices (%zu vs %zu)\n",
              getClassName().c_str(),
              indices_src.size(),
              indices_tgt.size());
    return;
  }
  if (!src_cov || src_cov->size() != cloud_src.size() || !tgt_cov
      || tgt_cov->size() != cloud_tgt.size()) {
    PCL_ERROR("[pcl_wgicp::%s::estimateRigidTransformationBFGS] Covariances matching "
              "both clouds are needed: call align() first or set them\n",
              getClassName().c_str());
    return;
  }
  core::KdTree::Points src, tgt;
  detail::toPoints(cloud_src, src);
  detail::toPoints(cloud_tgt, tgt);
  Eigen::Matrix4d T = transformation_matrix.template cast<double>();
  core::estimateWithFixedCorrespondences(src,
                                         *src_cov,
                                         indices_src,
                                         tgt,
                                         *tgt_cov,
                                         indices_tgt,
                                         core_.settings().max_inner_iterations,
                                         T);
  transformation_matrix = T.template cast<Scalar>();
}

PCL_WGICP_TEMPLATE void
PCL_WGICP_CLASS::computeRDerivative(const Vector6d& x,
                                    const Eigen::Matrix3d& dCost_dR_T,
                                    Vector6d& g) const
{
  core::eulerRotationGradient(x, dCost_dR_T, g);
}

#undef PCL_WGICP_CLASS
#undef PCL_WGICP_TEMPLATE

} // namespace pcl_wgicp

#include <pcl_wgicp/impl/wgicp_gradients.hpp>
