/**
 * SE(3) helpers. Convention used throughout the library: a twist
 * xi = (omega, v) in R^6 (rotation first, radians; translation in metres) acts
 * as a LEFT perturbation, T <- Exp(xi) * T.
 */
#pragma once

#include <pcl_wgicp/core/types.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace pcl_wgicp
{
namespace core
{

/** \brief The skew-symmetric matrix [v]x with [v]x * u = v x u. */
inline Eigen::Matrix3d
skew(const Eigen::Vector3d& v)
{
  Eigen::Matrix3d s;
  // clang-format off
  s <<     0.0, -v.z(),  v.y(),
         v.z(),    0.0, -v.x(),
        -v.y(),  v.x(),    0.0;
  // clang-format on
  return s;
}

/** \brief Rodrigues' formula: the rotation exp([omega]x), omega in radians. */
inline Eigen::Matrix3d
expSO3(const Eigen::Vector3d& omega)
{
  const double theta2 = omega.squaredNorm();
  const Eigen::Matrix3d W = skew(omega);
  if (theta2 < 1e-12) // second-order Taylor expansion near identity
    return Eigen::Matrix3d::Identity() + W + 0.5 * W * W;
  const double theta = std::sqrt(theta2);
  return Eigen::Matrix3d::Identity() + (std::sin(theta) / theta) * W
         + ((1.0 - std::cos(theta)) / theta2) * W * W;
}

/** \brief The rotation vector (radians) of a rotation matrix, inverse of expSO3. */
inline Eigen::Vector3d
logSO3(const Eigen::Matrix3d& R)
{
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

/** \brief Exp of the twist (omega, v) as a 4x4 rigid transform.
 *
 * We use the "decoupled" parameterisation that GICP implementations use: the
 * rotation is exp(omega) and the translation is v, i.e. Exp(xi) * T rotates
 * T about the origin and then shifts it by v. Its derivative at xi = 0 equals
 * that of the true SE(3) exponential, so Jacobians and gradients at the
 * optimum are the same, and it is cheaper and exactly invertible.
 */
inline Eigen::Matrix4d
expSE3(const Vector6d& xi)
{
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = expSO3(xi.head<3>());
  T.topRightCorner<3, 1>() = xi.tail<3>();
  return T;
}

/** \brief The twist xi with expSE3(xi) == T (inverse of expSE3). */
inline Vector6d
logSE3(const Eigen::Matrix4d& T)
{
  Vector6d xi;
  xi.head<3>() = logSO3(T.topLeftCorner<3, 3>());
  xi.tail<3>() = T.topRightCorner<3, 1>();
  return xi;
}

/** \brief Apply a left perturbation: returns Exp(xi) * T, re-orthonormalised. */
inline Eigen::Matrix4d
leftPerturb(const Vector6d& xi, const Eigen::Matrix4d& T)
{
  Eigen::Matrix4d out = expSE3(xi) * T;
  // Keep R on SO(3) despite accumulated round-off.
  const Eigen::Quaterniond q(out.topLeftCorner<3, 3>());
  out.topLeftCorner<3, 3>() = q.normalized().toRotationMatrix();
  out.row(3) << 0.0, 0.0, 0.0, 1.0;
  return out;
}

/** \brief The adjoint of T for twists (omega, v): P Exp(xi) P^-1 = Exp(Ad(P) xi) to
 * first order, Ad = [[R, 0], [[t]x R, R]]. It moves a left perturbation through a
 * product: perturbing B in A·B is perturbing A·B by Ad(A) xi, so a Hessian H for B's
 * perturbation is Ad(A)^-T H Ad(A)^-1 for A·B's. */
inline Matrix6d
adjointSE3(const Eigen::Matrix4d& T)
{
  Matrix6d ad = Matrix6d::Zero();
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  ad.topLeftCorner<3, 3>() = R;
  ad.bottomRightCorner<3, 3>() = R;
  ad.bottomLeftCorner<3, 3>() = skew(T.topRightCorner<3, 1>()) * R;
  return ad;
}

/** \brief Rotation angle of R in radians, in [0, pi]. */
inline double
rotationAngle(const Eigen::Matrix3d& R)
{
  const double c = std::max(-1.0, std::min(1.0, 0.5 * (R.trace() - 1.0)));
  return std::acos(c);
}

} // namespace core
} // namespace pcl_wgicp
