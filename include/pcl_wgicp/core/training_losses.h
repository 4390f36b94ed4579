/**
 * Losses and differentiable weight transforms used when training the weight
 * network through the registration (docs/ARCHITECTURE.md §4, "Weights for rejection
 * during training"). PCL-free; each forward function has an exact backward
 * (vector-Jacobian product) next to it.
 */
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>

namespace pcl_wgicp
{
namespace core
{

/** \brief A scalar loss of a pose and its gradient with respect to the 16
 * entries of the pose (feed it to leftPerturbationGradient or
 * WeightedGeneralizedIterativeClosestPoint::backpropagate). */
struct PoseLoss {
  double value = 0.0;
  Eigen::Matrix4d gradient = Eigen::Matrix4d::Zero(); ///< dL/dT
};

/** \brief L = sqrt(|T - T_gt|_F^2 + epsilon^2), the Frobenius pose loss made
 * differentiable at T = T_gt (the smoothing adds at most epsilon to L).
 * dL/dT = (T - T_gt) / L.
 * \param[in] T the estimated pose
 * \param[in] T_gt the ground-truth pose
 * \param[in] epsilon smoothing, in the loss's units (default 1e-6) */
inline PoseLoss
frobeniusPoseLoss(const Eigen::Matrix4d& T,
                  const Eigen::Matrix4d& T_gt,
                  double epsilon = 1e-6)
{
  PoseLoss out;
  const Eigen::Matrix4d diff = T - T_gt;
  out.value = std::sqrt(diff.squaredNorm() + epsilon * epsilon);
  out.gradient
      = out.value > 0.0 ? Eigen::Matrix4d(diff / out.value) : Eigen::Matrix4d::Zero();
  return out;
}

/** \brief Forward pass of the differentiable rejection, with what its backward needs.
 */
struct SigmoidRejection {
  Eigen::VectorXd weights; ///< w' = sigmoid(z)
  Eigen::VectorXd z;       ///< (w - mean) / std
  double mean = 0.0;       ///< mean(w)
  double stddev = 0.0;     ///< sqrt(var(w) + epsilon), var with divisor n
};

/** \brief w' = sigmoid((w - mean(w)) / std(w)) over one cloud's weights (the
 * paper's soft rejection: below-average points are pushed towards 0).
 * std uses the divisor n and is smoothed, std = sqrt(var + epsilon), so that a
 * constant weight vector maps to 0.5 everywhere instead of 0/0.
 * \param[in] w the weights of the points that take part (finite)
 * \param[in] epsilon variance smoothing (default 1e-12) */
inline SigmoidRejection
sigmoidRejection(const Eigen::VectorXd& w, double epsilon = 1e-12)
{
  SigmoidRejection out;
  const Eigen::Index n = w.size();
  if (n == 0)
    return out;
  out.mean = w.mean();
  const Eigen::VectorXd centred = w.array() - out.mean;
  out.stddev = std::sqrt(centred.squaredNorm() / static_cast<double>(n) + epsilon);
  out.z = centred / out.stddev;
  out.weights = (1.0 + (-out.z.array()).exp()).inverse().matrix();
  return out;
}

/** \brief Exact vector-Jacobian product of sigmoidRejection: dL/dw from
 * dL/dw'. Every w' depends on every w through mean and std:
 *   dL/dw_l = (g_l - mean(g) - z_l mean(g o z)) / std,  g = dL/dw' o w' o (1 - w').
 * \param[in] forward the result of sigmoidRejection(w)
 * \param[in] dL_dw_out dL/dw', same size as w */
inline Eigen::VectorXd
sigmoidRejectionBackward(const SigmoidRejection& forward,
                         const Eigen::VectorXd& dL_dw_out)
{
  const Eigen::Index n = forward.z.size();
  if (n == 0 || dL_dw_out.size() != n)
    return Eigen::VectorXd::Zero(dL_dw_out.size());
  const Eigen::ArrayXd s = forward.weights.array();
  const Eigen::ArrayXd gz = dL_dw_out.array() * s * (1.0 - s); // dL/dz
  const double mean_g = gz.mean();
  const double mean_gz = (gz * forward.z.array()).mean();
  return ((gz - mean_g - forward.z.array() * mean_gz) / forward.stddev).matrix();
}

} // namespace core
} // namespace pcl_wgicp
