/**
 * Exact gradients of the estimated pose by the implicit function theorem
 * (DESIGN §4), PCL-free.
 *
 * The solver (lm_solver.h) stops at a fixed point of its own iteration, i.e.
 * where the Gauss-Newton right-hand side vanishes:
 *
 *   g(xi; theta) = sum_i w^A_i sum_{j in N_i} omega_ij J_i^T M_ij d_ij = 0,
 *
 * evaluated at the perturbed pose Exp(xi) T* (left perturbation, xi = (omega,
 * v), core/se3.h), with the neighbour sets N_i frozen as
 * WgicpFactor::linearize found them at T*, while omega_ij, M_ij, d_ij and J_i
 * are re-evaluated at the perturbed pose. This g is exactly LinearSystem::g.
 * Because omega and M depend on the pose, g is not the gradient of the cost:
 * A = dg/dxi is not symmetric. It is the Gauss-Newton H plus
 *   - J's dependence on p:       [ -[u]x J ; 0 ],              u = M d,
 *   - M's dependence on R:       J^T M ([S u]x - S [u]x) on omega, S = R C^A R^T,
 *   - the softmax's (soft only): -sum_j w^A omega_ij (gamma_ij - beta_i)
 *                                 d_ij^T J_i / (tau w^B_j rho_ij),
 * with gamma_ij = J_i^T M_ij d_ij and beta_i = sum_j omega_ij gamma_ij.
 *
 * For parameters theta (weights, source points) the pose moves by
 * d xi* / d theta = -A^-1 dg/dtheta; for a loss L(T*) one adjoint solve
 * A^T lambda = dL/dxi gives dL/dtheta = -lambda^T dg/dtheta in one pass over
 * the pairs. All passes are deterministic for any thread count.
 *
 * Validity: the result is the derivative of the locally smooth branch on which
 * the neighbour sets do not change; it is meaningful only at a converged fixed
 * point (see kMaxFixedPointStep) with a well-conditioned A (see
 * kMinReciprocalCondition).
 */
#pragma once

#include <pcl_wgicp/core/parallel_reduce.h>
#include <pcl_wgicp/core/se3.h>
#include <pcl_wgicp/core/wgicp_factor.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace pcl_wgicp {
namespace core {

/** \brief Largest Gauss-Newton step norm |H^-1 g| (6-vector, radians and
 * metres mixed) at which a pose counts as a converged fixed point for
 * differentiation. The implicit gradient is exact at g = 0; at a step s away
 * its relative error is O(s / scene scale). */
constexpr double kMaxFixedPointStep = 1e-6;

/** \brief Smallest reciprocal condition number sigma_min / sigma_max of the
 * Jacobi-scaled A = D A D, D = diag(|A_kk|)^-1/2 (the scaling removes the
 * unit mismatch of radians and metres), at which A^-1 is trusted. Below it the
 * pose is (nearly) unobservable in some direction, e.g. collinear points, and
 * the gradient is meaningless. */
constexpr double kMinReciprocalCondition = 1e-10;

/** \brief A, the Gauss-Newton H and g of the frozen-neighbour fixed-point map at one pose. */
struct FixedPointSystem {
  Matrix6d A = Matrix6d::Zero();  ///< exact dg/dxi (left perturbation), not symmetric
  Matrix6d H = Matrix6d::Zero();  ///< its Gauss-Newton part, sum w J^T M J
  Vector6d g = Vector6d::Zero();  ///< sum w J^T M d, equals LinearSystem::g
  int num_pairs = 0;              ///< pairs with non-zero weight w^A omega

  FixedPointSystem&
  operator+=(const FixedPointSystem& o)
  {
    A += o.A;
    H += o.H;
    g += o.g;
    num_pairs += o.num_pairs;
    return *this;
  }
};

/** \brief The weight 1e-6 below which WgicpFactor clamps w^B inside the
 * softmax (its kMinTargetWeight). Below it the softmax does not depend on w^B. */
constexpr double kSoftmaxMinTargetWeight = 1e-6;

namespace detail {

/** One pair (i, j) re-evaluated at a pose. */
struct PairEval {
  int target = -1;
  int slot = 0;                          ///< index into the pairs vector
  Eigen::Vector3d d = Eigen::Vector3d::Zero();  ///< b_j - p_i, metres
  double rho = 0.0;                      ///< sqrt(|d|^2 + delta^2)
  double omega = 0.0;                    ///< softmax weight or w^B_j
  double softmax_scale = 0.0;            ///< 1 / (tau w^B_j rho) (soft; 0 for hard)
  double weight_scale = 0.0;             ///< rho / (tau (w^B_j)^2) (soft, 0 when clamped)
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  Eigen::Vector3d u = Eigen::Vector3d::Zero();  ///< M d
  Vector6d gamma = Vector6d::Zero();     ///< J^T M d
};

/** One active source point and its pairs at a pose. */
struct SourceEval {
  int source = -1;                       ///< cloud index i
  double wa = 0.0;                       ///< w^A_i
  Eigen::Vector3d p = Eigen::Vector3d::Zero();  ///< R a_i + t
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();  ///< R C^A_i R^T
  Eigen::Matrix<double, 3, 6> J;         ///< [[p]x, -I]
  Vector6d beta = Vector6d::Zero();      ///< sum_j omega_ij gamma_ij
  int count = 0;                         ///< valid entries of pairs
};

/** Re-evaluates active source s (slots [s k_d, (s+1) k_d)) at (R, t), exactly
 * as WgicpFactor::linearizeSource does but with the neighbours taken from
 * `pairs` instead of searched. `out` needs k_d entries. */
inline void
evaluateSource(const FactorInput& in,
               const std::vector<FactorPair>& pairs,
               const FactorSettings& settings,
               int kd,
               int s,
               const Eigen::Matrix3d& R,
               const Eigen::Vector3d& t,
               SourceEval& src,
               PairEval* out)
{
  const int i = (*in.active_source)[s];
  src.source = i;
  src.wa = (*in.source_weights)[i];
  src.p = R * (*in.source_points)[i].cast<double>() + t;
  src.S = R * (*in.source_covariances)[i] * R.transpose();
  src.J.leftCols<3>() = skew(src.p);
  src.J.rightCols<3>() = -Eigen::Matrix3d::Identity();
  src.beta.setZero();
  src.count = 0;
  const std::size_t base = static_cast<std::size_t>(s) * kd;
  for (int m = 0; m < kd; ++m) {
    const FactorPair& pr = pairs[base + m];
    if (pr.target < 0)
      continue;
    PairEval& e = out[src.count++];
    e.target = pr.target;
    e.slot = static_cast<int>(base + m);
    e.d = (*in.target_points)[pr.target].cast<double>() - src.p;
    e.rho = std::sqrt(e.d.squaredNorm() + settings.delta * settings.delta);
  }
  if (src.count == 0)
    return;

  if (kd == 1) {
    PairEval& e = out[0];
    e.omega = (*in.target_weights)[e.target];
    e.softmax_scale = 0.0;
    e.weight_scale = 0.0;
  }
  else {
    double max_logit = -std::numeric_limits<double>::infinity();
    for (int m = 0; m < src.count; ++m) {
      PairEval& e = out[m];
      const double wb_raw = (*in.target_weights)[e.target];
      const bool clamped = !(wb_raw > kSoftmaxMinTargetWeight);
      const double wb = clamped ? kSoftmaxMinTargetWeight : wb_raw;
      e.omega = -e.rho / (settings.tau * wb); // the logit, for now
      e.softmax_scale = 1.0 / (settings.tau * wb * e.rho);
      e.weight_scale = clamped ? 0.0 : e.rho / (settings.tau * wb * wb);
      max_logit = std::max(max_logit, e.omega);
    }
    double sum = 0.0;
    for (int m = 0; m < src.count; ++m) {
      out[m].omega = std::exp(out[m].omega - max_logit);
      sum += out[m].omega;
    }
    for (int m = 0; m < src.count; ++m)
      out[m].omega /= sum;
  }

  for (int m = 0; m < src.count; ++m) {
    PairEval& e = out[m];
    e.M = ((*in.target_covariances)[e.target] + src.S).inverse();
    e.u = e.M * e.d;
    e.gamma.noalias() = src.J.transpose() * e.u;
    src.beta += e.omega * e.gamma;
  }
}

/** True when the pairs vector matches the input and settings. */
inline bool
pairsMatch(const FactorInput& in, const std::vector<FactorPair>& pairs, int kd)
{
  return in.active_source && pairs.size() == in.active_source->size() * static_cast<std::size_t>(kd);
}

} // namespace detail

/** \brief The fixed-point system at pose T with the neighbour sets of `pairs` frozen.
 *
 * omega, M, d and J are re-evaluated at T; at the pose where the pairs were
 * found (WgicpFactor::linearize(T)) g and H equal its LinearSystem.
 * \param[in] input the clouds, as given to the WgicpFactor
 * \param[in] pairs WgicpFactor::pairs(): slots [s k_d, (s+1) k_d) per active source s
 * \param[in] settings the factor's settings (k_d, tau, delta, threads)
 * \param[in] T the pose (target <- source)
 * \param[in] exact false: skip the non-Gauss-Newton terms (A = H), cheaper
 */
inline FixedPointSystem
linearizeFixedPoint(const FactorInput& input,
                    const std::vector<FactorPair>& pairs,
                    const FactorSettings& settings,
                    const Eigen::Matrix4d& T,
                    bool exact = true)
{
  const int kd = std::max(1, settings.num_neighbours);
  if (!detail::pairsMatch(input, pairs, kd)) {
    FixedPointSystem bad;
    bad.A.setConstant(std::numeric_limits<double>::quiet_NaN());
    return bad;
  }
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T.topRightCorner<3, 1>();
  const int n = static_cast<int>(input.active_source->size());
  auto block = [&](int begin, int end, FixedPointSystem& acc) {
    std::vector<detail::PairEval> ev(kd);
    detail::SourceEval src;
    for (int s = begin; s < end; ++s) {
      detail::evaluateSource(input, pairs, settings, kd, s, R, t, src, ev.data());
      for (int m = 0; m < src.count; ++m) {
        const detail::PairEval& e = ev[m];
        const double w = src.wa * e.omega;
        if (w == 0.0)
          continue;
        ++acc.num_pairs;
        const Eigen::Matrix<double, 3, 6> MJ = e.M * src.J;
        const Matrix6d JMJ = src.J.transpose() * MJ;
        acc.H.noalias() += w * JMJ;
        acc.g.noalias() += w * e.gamma;
        if (!exact)
          continue;
        acc.A.noalias() += w * JMJ;
        // J depends on p: d(J^T) u = [[dp]x^T u; 0] = -[u]x J dxi on the rotation rows.
        acc.A.topRows<3>().noalias() -= w * skew(e.u) * src.J;
        // M depends on R: dM d = M ([S u]x - S [u]x) domega.
        const Eigen::Matrix3d dMd = e.M * (skew(src.S * e.u) - src.S * skew(e.u));
        acc.A.leftCols<3>().noalias() += w * src.J.transpose() * dMd;
        // The softmax depends on d: d omega_ij = omega_ij (dl_ij - sum_m omega_im dl_im)
        // with dl_ij = -d_ij^T J dxi / (tau w^B_j rho_ij); summed over j this is
        // sum_j omega_ij dl_ij (gamma_ij - beta_i).
        if (kd > 1) {
          const Eigen::Matrix<double, 1, 6> dJ = e.d.transpose() * src.J;
          acc.A.noalias() -= (w * e.softmax_scale) * (e.gamma - src.beta) * dJ;
        }
      }
    }
  };
  FixedPointSystem sys = deterministicReduce(n, settings.threads, FixedPointSystem(), block);
  if (!exact)
    sys.A = sys.H;
  return sys;
}

/** \brief Gradient of a loss with respect to the left perturbation xi of T
 * from its gradient with respect to the 16 entries of T.
 *
 * With Exp(xi) T = [exp(omega) R, exp(omega) t + v] (to first order the true
 * SE(3) exponential too): dL/domega = vee(Y - Y^T), Y = G_R R^T + G_t t^T,
 * dL/dv = G_t, where G_R, G_t are the rotation and translation blocks of
 * dL_dT. The bottom row of dL_dT is ignored (it is constant).
 */
inline Vector6d
leftPerturbationGradient(const Eigen::Matrix4d& dL_dT, const Eigen::Matrix4d& T)
{
  const Eigen::Matrix3d GR = dL_dT.topLeftCorner<3, 3>();
  const Eigen::Vector3d Gt = dL_dT.topRightCorner<3, 1>();
  const Eigen::Matrix3d Y = GR * T.topLeftCorner<3, 3>().transpose() +
                            Gt * T.topRightCorner<3, 1>().transpose();
  Vector6d out;
  out << Y(2, 1) - Y(1, 2), Y(0, 2) - Y(2, 0), Y(1, 0) - Y(0, 1), Gt;
  return out;
}

/** \brief Refine a pose to the fixed point g = 0 of the frozen-neighbour map by
 * Newton's method on g with the exact A (quadratic convergence), e.g. to
 * re-converge after a parameter change in a finite-difference check, or to
 * polish a float solution before differentiating it.
 * \param[in,out] T the pose, refined in place (unchanged if a step fails)
 * \param[in] step_tolerance stop when the Newton step norm is below it
 * \param[in] max_iterations at most this many steps
 * \param[out] last_step optional: the norm of the last step taken
 * \return true when the step fell below step_tolerance
 */
inline bool
refineFixedPoint(const FactorInput& input,
                 const std::vector<FactorPair>& pairs,
                 const FactorSettings& settings,
                 Eigen::Matrix4d& T,
                 double step_tolerance = 1e-12,
                 int max_iterations = 30,
                 double* last_step = nullptr)
{
  double norm = std::numeric_limits<double>::infinity();
  for (int it = 0; it < max_iterations; ++it) {
    const FixedPointSystem sys = linearizeFixedPoint(input, pairs, settings, T);
    if (!sys.A.allFinite() || !sys.g.allFinite())
      break;
    const Vector6d step = sys.A.fullPivLu().solve(-sys.g);
    if (!step.allFinite())
      break;
    norm = step.norm();
    T = leftPerturb(step, T);
    if (norm < step_tolerance) {
      if (last_step)
        *last_step = norm;
      return true;
    }
  }
  if (last_step)
    *last_step = norm;
  return false;
}

/** \brief Thresholds of ImplicitPoseGradient. */
struct ImplicitGradientSettings {
  double max_fixed_point_step = kMaxFixedPointStep;          ///< see kMaxFixedPointStep
  double min_reciprocal_condition = kMinReciprocalCondition; ///< see kMinReciprocalCondition
  bool exact = true;  ///< false: use the Gauss-Newton H as A (wrong; for comparisons only)
};

/** \brief Why an implicit gradient is or is not available. */
enum class GradientStatus {
  ok,               ///< usable
  invalid_input,    ///< pairs do not match the input, or T is not a finite rigid transform
  ill_conditioned,  ///< A is singular or its scaled reciprocal condition is below threshold
  not_converged     ///< the Gauss-Newton step at T is above max_fixed_point_step
};

/** \brief Human-readable status. */
inline const char*
toString(GradientStatus status)
{
  switch (status) {
  case GradientStatus::ok:
    return "ok";
  case GradientStatus::invalid_input:
    return "invalid input (pairs do not match the clouds, or the pose is not a finite rigid "
           "transform)";
  case GradientStatus::ill_conditioned:
    return "ill-conditioned fixed-point Jacobian A (the pose is not observable in some "
           "direction)";
  case GradientStatus::not_converged:
    return "not converged (the Gauss-Newton step at the final pose is too large)";
  }
  return "unknown";
}

/** \brief Implicit gradient of the fixed point T* with respect to the weights
 * and source points, for a frozen problem.
 *
 * Construct it at T* with the pairs WgicpFactor::linearize(T*) cached; it
 * builds A once (one pass over the pairs) and factorises it (full-pivot LU;
 * the condition number comes from an SVD of the Jacobi-scaled 6x6 A). All
 * matrices are indexed like the clouds (N = source_points->size(),
 * M = target_points->size()); points that have no pair get zero columns.
 * Covariances are held fixed. When status() is not ok every Jacobian and
 * gradient is returned as zeros of the right size (never NaN).
 *
 * The input arrays and the pairs must outlive this object.
 */
class ImplicitPoseGradient {
public:
  /** \brief Gradients of a loss with respect to the parameters (one VJP). */
  struct Gradients {
    Eigen::VectorXd source_weights;  ///< dL/dw^A, N entries
    Eigen::VectorXd target_weights;  ///< dL/dw^B, M entries
    Eigen::VectorXd source_points;   ///< dL/da, 3N entries (x, y, z per point)
  };

  /** \param[in] input the clouds the factor was built from
   * \param[in] pairs WgicpFactor::pairs() after linearize(T)
   * \param[in] settings the factor's settings
   * \param[in] T the converged pose T*
   * \param[in] gradient_settings validity thresholds */
  ImplicitPoseGradient(const FactorInput& input,
                       const std::vector<FactorPair>& pairs,
                       const FactorSettings& settings,
                       const Eigen::Matrix4d& T,
                       const ImplicitGradientSettings& gradient_settings = ImplicitGradientSettings())
  : in_(input), pairs_(pairs), settings_(settings), T_(T)
  {
    kd_ = std::max(1, settings_.num_neighbours);
    const Eigen::Matrix3d R = T_.topLeftCorner<3, 3>();
    const bool rigid = T_.allFinite() &&
                       (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() <
                           1e-6 &&
                       R.determinant() > 0.0;
    if (!detail::pairsMatch(in_, pairs_, kd_) || !rigid || !in_.source_points ||
        !in_.target_points)
      return;  // status_ stays invalid_input
    sys_ = linearizeFixedPoint(in_, pairs_, settings_, T_, gradient_settings.exact);
    status_ = GradientStatus::ill_conditioned;
    if (!sys_.A.allFinite() || !sys_.H.allFinite() || !sys_.g.allFinite())
      return;
    // Jacobi scaling D A D makes the condition number unit-free.
    Vector6d scale;
    for (int k = 0; k < 6; ++k) {
      const double a = std::abs(sys_.A(k, k));
      scale[k] = a > 0.0 ? 1.0 / std::sqrt(a) : 0.0;
    }
    const Matrix6d scaled = scale.asDiagonal() * sys_.A * scale.asDiagonal();
    const Vector6d sv = Eigen::JacobiSVD<Matrix6d>(scaled).singularValues();
    rcond_ = sv[0] > 0.0 && std::isfinite(sv[0]) ? sv[5] / sv[0] : 0.0;
    if (!(rcond_ >= gradient_settings.min_reciprocal_condition))
      return;
    lu_.compute(sys_.A);
    step_ = sys_.H.fullPivLu().solve(-sys_.g).norm();
    if (!(step_ <= gradient_settings.max_fixed_point_step)) {
      status_ = GradientStatus::not_converged;
      return;
    }
    status_ = GradientStatus::ok;
  }

  /** \brief Whether the gradients are usable, and if not why. */
  GradientStatus
  status() const
  {
    return status_;
  }

  /** \brief status() == ok. */
  bool
  valid() const
  {
    return status_ == GradientStatus::ok;
  }

  /** \brief Reciprocal condition number of the Jacobi-scaled A (0 when singular). */
  double
  reciprocalCondition() const
  {
    return rcond_;
  }

  /** \brief Norm of the Gauss-Newton step -H^-1 g at T (infinity when not computed). */
  double
  fixedPointStep() const
  {
    return step_;
  }

  /** \brief A, H and g at T*. */
  const FixedPointSystem&
  system() const
  {
    return sys_;
  }

  /** \brief The adjoint lambda solving A^T lambda = dL/dxi. */
  Vector6d
  adjoint(const Vector6d& dL_dxi) const
  {
    if (!valid())
      return Vector6d::Zero();
    return lu_.transpose().solve(dL_dxi);
  }

  /** \brief dg/dw^A (6 x N): column i is beta_i. */
  Eigen::MatrixXd
  partialSourceWeights() const
  {
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(6, sourceSize());
    forEachSource([&](const detail::SourceEval& src, const detail::PairEval*) {
      out.col(src.source) = src.beta;
    });
    return out;
  }

  /** \brief dg/dw^B (6 x M). Soft: sum_{i: j in N_i} w^A_i omega_ij rho_ij /
   * (tau (w^B_j)^2) (gamma_ij - beta_i); hard: sum_{i: nn(i) = j} w^A_i gamma_i. */
  Eigen::MatrixXd
  partialTargetWeights() const
  {
    std::vector<Vector6d, Eigen::aligned_allocator<Vector6d>> per_pair(pairs_.size(),
                                                                       Vector6d::Zero());
    forEachSource([&](const detail::SourceEval& src, const detail::PairEval* ev) {
      for (int m = 0; m < src.count; ++m)
        per_pair[ev[m].slot] = targetWeightTerm(src, ev[m]);
    });
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(6, targetSize());
    for (std::size_t k = 0; k < pairs_.size(); ++k)  // serial scatter: deterministic
      if (pairs_[k].target >= 0)
        out.col(pairs_[k].target) += per_pair[k];
    return out;
  }

  /** \brief dg/da (6 x 3N), covariances held fixed: for point i,
   * w^A_i sum_j omega_ij [G_ij + (gamma_ij - beta_i) d_ij^T / (tau w^B_j rho_ij)] R,
   * G_ij = [[M_ij d_ij]x + [p_i]x M_ij; M_ij]. */
  Eigen::MatrixXd
  partialSourcePoints() const
  {
    Eigen::MatrixXd out = Eigen::MatrixXd::Zero(6, 3 * sourceSize());
    forEachSource([&](const detail::SourceEval& src, const detail::PairEval* ev) {
      out.middleCols<3>(3 * static_cast<Eigen::Index>(src.source)) = pointTerm(src, ev);
    });
    return out;
  }

  /** \brief d xi* / d w^A = -A^-1 dg/dw^A (6 x N). */
  Eigen::MatrixXd
  poseJacobianSourceWeights() const
  {
    Eigen::MatrixXd partial = partialSourceWeights();
    if (!valid())
      return Eigen::MatrixXd::Zero(6, partial.cols());
    return -lu_.solve(partial);
  }

  /** \brief d xi* / d w^B = -A^-1 dg/dw^B (6 x M). */
  Eigen::MatrixXd
  poseJacobianTargetWeights() const
  {
    Eigen::MatrixXd partial = partialTargetWeights();
    if (!valid())
      return Eigen::MatrixXd::Zero(6, partial.cols());
    return -lu_.solve(partial);
  }

  /** \brief d xi* / d a = -A^-1 dg/da (6 x 3N). */
  Eigen::MatrixXd
  poseJacobianSourcePoints() const
  {
    Eigen::MatrixXd partial = partialSourcePoints();
    if (!valid())
      return Eigen::MatrixXd::Zero(6, partial.cols());
    return -lu_.solve(partial);
  }

  /** \brief dL/d(parameters) = -lambda^T dg/d(parameters), A^T lambda = dL/dxi,
   * in one pass over the pairs, without forming any Jacobian.
   * \param[in] dL_dxi gradient of the loss with respect to the left perturbation of T*
   * \param[in] with_points false: skip dL/da (source_points is then left empty) */
  Gradients
  vectorJacobianProduct(const Vector6d& dL_dxi, bool with_points = true) const
  {
    Gradients out;
    out.source_weights = Eigen::VectorXd::Zero(sourceSize());
    out.target_weights = Eigen::VectorXd::Zero(targetSize());
    if (with_points)
      out.source_points = Eigen::VectorXd::Zero(3 * sourceSize());
    if (!valid())
      return out;
    const Vector6d lambda = adjoint(dL_dxi);
    std::vector<double> per_pair(pairs_.size(), 0.0);
    forEachSource([&](const detail::SourceEval& src, const detail::PairEval* ev) {
      out.source_weights[src.source] = -lambda.dot(src.beta);
      for (int m = 0; m < src.count; ++m)
        per_pair[ev[m].slot] = -lambda.dot(targetWeightTerm(src, ev[m]));
      if (with_points)
        out.source_points.segment<3>(3 * static_cast<Eigen::Index>(src.source)) =
            -(lambda.transpose() * pointTerm(src, ev)).transpose();
    });
    for (std::size_t k = 0; k < pairs_.size(); ++k)  // serial scatter: deterministic
      if (pairs_[k].target >= 0)
        out.target_weights[pairs_[k].target] += per_pair[k];
    return out;
  }

private:
  Eigen::Index
  sourceSize() const
  {
    return in_.source_points ? static_cast<Eigen::Index>(in_.source_points->size()) : 0;
  }

  Eigen::Index
  targetSize() const
  {
    return in_.target_points ? static_cast<Eigen::Index>(in_.target_points->size()) : 0;
  }

  /** Calls f(source, pairs) for every active source at T*, in parallel; f may
   * write only to per-source or per-slot storage. */
  template <typename F>
  void
  forEachSource(F&& f) const
  {
    if (!detail::pairsMatch(in_, pairs_, kd_))
      return;
    const Eigen::Matrix3d R = T_.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = T_.topRightCorner<3, 1>();
    const int n = static_cast<int>(in_.active_source->size());
    const int block = 256;
    const int num_blocks = (n + block - 1) / block;
#pragma omp parallel num_threads(std::max(1, settings_.threads))
    {
      std::vector<detail::PairEval> ev(kd_);
      detail::SourceEval src;
#pragma omp for schedule(static)
      for (int b = 0; b < num_blocks; ++b) {
        for (int s = b * block; s < std::min(n, (b + 1) * block); ++s) {
          detail::evaluateSource(in_, pairs_, settings_, kd_, s, R, t, src, ev.data());
          f(static_cast<const detail::SourceEval&>(src),
            static_cast<const detail::PairEval*>(ev.data()));
        }
      }
    }
  }

  /** d g / d w^B_j restricted to the pair (i, j). */
  Vector6d
  targetWeightTerm(const detail::SourceEval& src, const detail::PairEval& e) const
  {
    if (kd_ == 1)
      return src.wa * e.gamma;
    return (src.wa * e.omega * e.weight_scale) * (e.gamma - src.beta);
  }

  /** d g / d a_i (6 x 3). */
  Eigen::Matrix<double, 6, 3>
  pointTerm(const detail::SourceEval& src, const detail::PairEval* ev) const
  {
    Eigen::Matrix<double, 6, 3> acc = Eigen::Matrix<double, 6, 3>::Zero();
    const Eigen::Matrix3d P = skew(src.p);
    for (int m = 0; m < src.count; ++m) {
      const detail::PairEval& e = ev[m];
      if (e.omega == 0.0)
        continue;
      Eigen::Matrix<double, 6, 3> G;
      G.topRows<3>() = skew(e.u) + P * e.M;
      G.bottomRows<3>() = e.M;
      if (kd_ > 1)
        G.noalias() += e.softmax_scale * (e.gamma - src.beta) * e.d.transpose();
      acc += e.omega * G;
    }
    return src.wa * acc * T_.topLeftCorner<3, 3>();
  }

  FactorInput in_;
  const std::vector<FactorPair>& pairs_;
  FactorSettings settings_;
  Eigen::Matrix4d T_;
  int kd_ = 1;
  FixedPointSystem sys_;
  Eigen::FullPivLU<Matrix6d> lu_;
  double rcond_ = 0.0;
  double step_ = std::numeric_limits<double>::infinity();
  GradientStatus status_ = GradientStatus::invalid_input;
};

} // namespace core
} // namespace pcl_wgicp
