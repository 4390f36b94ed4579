/**
 * Gradients of the estimated pose (DESIGN §3-4): the PCL glue around
 * core::ImplicitPoseGradient. The maths lives in core/implicit_gradient.h.
 */
#pragma once

#include <pcl_wgicp/core/implicit_gradient.h>
#include <pcl_wgicp/wgicp.h>

#include <pcl/console/print.h>

#include <Eigen/Geometry>

#include <cstdio>
#include <string>

namespace pcl_wgicp {
namespace detail {

/** A number in %.3g for the refusal messages. */
inline std::string
shortNumber(double value)
{
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.3g", value);
  return buffer;
}

} // namespace detail

template <typename PointSource, typename PointTarget, typename Scalar>
template <typename UseGradient>
bool
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::withImplicitGradient(
    const char* caller, UseGradient&& use)
{
  gradient_step_norm_ = std::numeric_limits<double>::infinity();
  gradient_reciprocal_condition_ = 0.0;
  auto refuse = [&](const std::string& why) {
    PCL_ERROR("[pcl_wgicp::%s::%s] no gradient: %s\n", getClassName().c_str(), caller, why.c_str());
    return false;
  };
  if (!converged_ || solver_status_ != core::LmStatus::converged)
    return refuse(std::string("align() was not called or did not converge (") +
                  core::toString(solver_status_) + ")");
  if (!input_ || !target_ || source_dirty_ || target_dirty_ ||
      source_points_.size() != input_->size() || target_points_.size() != target_->size() ||
      !input_covariances_ || input_covariances_->size() != source_points_.size() ||
      !target_covariances_ || target_covariances_->size() != target_points_.size() ||
      source_weights_.size() != source_points_.size() ||
      target_weights_.size() != target_points_.size() || active_source_.empty())
    return refuse("the clouds or covariances changed since align(); align again");

  // T* in double, re-orthonormalised (a float T* is rigid to ~1e-7 only).
  Eigen::Matrix4d T = final_transformation_.template cast<double>();
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  if (!T.allFinite() || R.determinant() <= 0.0 ||
      (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-5)
    return refuse("the final transformation is not a finite rigid transform");
  T.topLeftCorner<3, 3>() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
  T.row(3) << 0.0, 0.0, 0.0, 1.0;

  const core::FactorInput input = factorInput();
  const core::FactorSettings settings = factorSettings();
  core::WgicpFactor factor(input, makeTargetSearch(), settings);
  const core::LinearSystem sys = factor.linearize(T);
  if (sys.num_pairs < std::max(1, static_cast<int>(min_number_correspondences_)))
    return refuse("too few correspondences at the final transformation (" +
                  std::to_string(sys.num_pairs) + ")");

  const core::ImplicitPoseGradient gradient(input, factor.pairs(), settings, T);
  gradient_step_norm_ = gradient.fixedPointStep();
  gradient_reciprocal_condition_ = gradient.reciprocalCondition();
  switch (gradient.status()) {
  case core::GradientStatus::ok:
    break;
  case core::GradientStatus::not_converged:
    return refuse("not converged tightly enough: the Gauss-Newton step at the final "
                  "transformation is " + detail::shortNumber(gradient.fixedPointStep()) +
                  " > " + detail::shortNumber(core::kMaxFixedPointStep) +
                  " (lower setTransformationEpsilon and setRotationEpsilon)");
  case core::GradientStatus::ill_conditioned:
    return refuse("ill-conditioned problem: reciprocal condition of the fixed-point "
                  "Jacobian " + detail::shortNumber(gradient.reciprocalCondition()) + " < " +
                  detail::shortNumber(core::kMinReciprocalCondition) +
                  " (the pose is not observable in some direction)");
  case core::GradientStatus::invalid_input:
    return refuse(core::toString(gradient.status()));
  }
  use(gradient, T);
  return true;
}

template <typename PointSource, typename PointTarget, typename Scalar>
bool
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::computeGradients()
{
  const Eigen::Index n = input_ ? static_cast<Eigen::Index>(input_->size()) : 0;
  const Eigen::Index m = target_ ? static_cast<Eigen::Index>(target_->size()) : 0;
  jacobian_source_weights_ = Eigen::MatrixXd::Zero(6, n);
  jacobian_target_weights_ = Eigen::MatrixXd::Zero(6, m);
  jacobian_source_points_ = Eigen::MatrixXd::Zero(6, 3 * n);
  return withImplicitGradient("computeGradients",
                              [&](const core::ImplicitPoseGradient& gradient, const Eigen::Matrix4d&) {
                                jacobian_source_weights_ = gradient.poseJacobianSourceWeights();
                                jacobian_target_weights_ = gradient.poseJacobianTargetWeights();
                                jacobian_source_points_ = gradient.poseJacobianSourcePoints();
                              });
}

template <typename PointSource, typename PointTarget, typename Scalar>
typename WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::WeightGradients
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::backpropagate(
    const Eigen::Matrix4d& dL_dT)
{
  WeightGradients out;
  out.source = Eigen::VectorXd::Zero(input_ ? static_cast<Eigen::Index>(input_->size()) : 0);
  out.target = Eigen::VectorXd::Zero(target_ ? static_cast<Eigen::Index>(target_->size()) : 0);
  if (!dL_dT.allFinite()) {
    PCL_ERROR("[pcl_wgicp::%s::backpropagate] no gradient: dL/dT is not finite\n",
              getClassName().c_str());
    return out;
  }
  out.valid = withImplicitGradient(
      "backpropagate", [&](const core::ImplicitPoseGradient& gradient, const Eigen::Matrix4d& T) {
        const core::ImplicitPoseGradient::Gradients g = gradient.vectorJacobianProduct(
            core::leftPerturbationGradient(dL_dT, T), /*with_points=*/false);
        out.source = g.source_weights;
        out.target = g.target_weights;
      });
  return out;
}

} // namespace pcl_wgicp
