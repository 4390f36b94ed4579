/**
 * Gradients of the estimated pose: the PCL glue around
 * core::WeightedGicp::implicitGradient. The maths lives in core/implicit_gradient.h.
 */
#pragma once

#include <pcl_wgicp/wgicp.h>

#include <pcl_wgicp/core/implicit_gradient.h>

#include <pcl/console/print.h>

#include <string>

namespace pcl_wgicp
{

template <typename PointSource, typename PointTarget, typename Scalar>
bool
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::
    gradientInputValid(const char* caller)
{
  core_.resetGradientDiagnostics();
  std::string why;
  if (!converged_ || solver_status_ != core::LmStatus::converged)
    why = std::string("align() was not called or did not converge (")
          + core::toString(solver_status_) + ")";
  else if (!input_ || !target_ || core_.source().points.size() != input_->size()
           || core_.target().points.size() != target_->size())
    why = "the clouds or covariances changed since align(); align again";
  else
    return true;
  PCL_ERROR("[pcl_wgicp::%s::%s] no gradient: %s\n",
            getClassName().c_str(),
            caller,
            why.c_str());
  return false;
}

template <typename PointSource, typename PointTarget, typename Scalar>
bool
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::
    computeGradients()
{
  const Eigen::Index n = input_ ? static_cast<Eigen::Index>(input_->size()) : 0;
  const Eigen::Index m = target_ ? static_cast<Eigen::Index>(target_->size()) : 0;
  jacobian_source_weights_ = Eigen::MatrixXd::Zero(6, n);
  jacobian_target_weights_ = Eigen::MatrixXd::Zero(6, m);
  jacobian_source_points_ = Eigen::MatrixXd::Zero(6, 3 * n);
  if (!gradientInputValid("computeGradients"))
    return false;
  std::string why;
  const bool ok = core_.implicitGradient(
      final_transformation_.template cast<double>(),
      why,
      [&](const core::ImplicitPoseGradient& gradient, const Eigen::Matrix4d&) {
        // Into the members' storage: no 6 x N matrix is allocated per call.
        gradient.poseJacobianSourceWeights(jacobian_source_weights_);
        gradient.poseJacobianTargetWeights(jacobian_target_weights_);
        gradient.poseJacobianSourcePoints(jacobian_source_points_);
      });
  if (!ok)
    PCL_ERROR("[pcl_wgicp::%s::computeGradients] no gradient: %s\n",
              getClassName().c_str(),
              why.c_str());
  return ok;
}

template <typename PointSource, typename PointTarget, typename Scalar>
typename WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::
    WeightGradients
    WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::
        backpropagate(const Eigen::Matrix4d& dL_dT)
{
  WeightGradients out;
  out.source
      = Eigen::VectorXd::Zero(input_ ? static_cast<Eigen::Index>(input_->size()) : 0);
  out.target
      = Eigen::VectorXd::Zero(target_ ? static_cast<Eigen::Index>(target_->size()) : 0);
  if (!dL_dT.allFinite()) {
    PCL_ERROR("[pcl_wgicp::%s::backpropagate] no gradient: dL/dT is not finite\n",
              getClassName().c_str());
    return out;
  }
  if (!gradientInputValid("backpropagate"))
    return out;
  std::string why;
  out.valid = core_.implicitGradient(
      final_transformation_.template cast<double>(),
      why,
      [&](const core::ImplicitPoseGradient& gradient, const Eigen::Matrix4d& T) {
        const core::ImplicitPoseGradient::Gradients g = gradient.vectorJacobianProduct(
            core::leftPerturbationGradient(dL_dT, T), /*with_points=*/false);
        out.source = g.source_weights;
        out.target = g.target_weights;
      });
  if (!out.valid)
    PCL_ERROR("[pcl_wgicp::%s::backpropagate] no gradient: %s\n",
              getClassName().c_str(),
              why.c_str());
  return out;
}

} // namespace pcl_wgicp
