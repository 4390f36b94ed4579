/**
 * Exact gradients of the estimated pose by the implicit function theorem
 * (docs/ARCHITECTURE.md §4), PCL-free.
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

namespace pcl_wgicp
{
namespace core
{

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

/** \brief A, the Gauss-Newton H and g of the frozen-neighbour fixed-point map at one
 * pose. */
struct FixedPointSystem {
  Matrix6d A = Matrix6d::Zero(); ///< exact dg/dxi (left perturbation), not symmetric
  Matrix6d H = Matrix6d::Zero(); ///< its Gauss-Newton part, sum w J^T M J
  Vector6d g = Vector6d::Zero(); ///< sum w J^T M d, equals LinearSystem::g
  int num_pairs = 0;             ///< pairs with non-zero weight w^A omega

  FixedPointSystem& operator+=(const FixedPointSystem& o)
  {
    A += o.A;
    H += o.H;
    g += o.g;
    num_pairs += o.num_pairs;
    return *this;
  }
};

namespace detail
{

/** One pair (i, j) re-evaluated at a pose. */
struct PairEval {
  int target = -1;
  int slot = 0;                                ///< index into the pairs vector
  Eigen::Vector3d d = Eigen::Vector3d::Zero(); ///< b_j - p_i, metres
  double rho = 0.0;                            ///< sqrt(|d|^2 + delta^2)
  double omega = 0.0;                          ///< softmax weight or w^B_j
  double softmax_scale = 0.0; ///< 1 / (tau w^B_j rho) (soft; 0 for hard)
  double weight_scale = 0.0;  ///< rho / (tau (w^B_j)^2) (soft, 0 when clamped)
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  Eigen::Vector3d u = Eigen::Vector3d::Zero(); ///< M d
  Vector6d gamma = Vector6d::Zero();           ///< J^T M d
};

/** One active source point and its pairs at a pose. */
struct SourceEval {
  int source = -1;                             ///< cloud index i
  double wa = 0.0;                             ///< w^A_i
  Eigen::Vector3d p = Eigen::Vector3d::Zero(); ///< R a_i + t
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero(); ///< R C^A_i R^T
  Eigen::Matrix<double, 3, 6> J;               ///< [[p]x, -I]
  Vector6d beta = Vector6d::Zero();            ///< sum_j omega_ij gamma_ij
  int count = 0;                               ///< valid entries of pairs
};

/** Re-evaluates active source s (slots [s k_d, (s+1) k_d)) at (R, t), exactly
 * as WgicpFactor::linearizeSource does but with the neighbours taken from
 * `pairs` instead of searched. `out` needs k_d entries. */
void evaluateSource(const FactorInput& in,
                    const std::vector<FactorPair>& pairs,
                    const FactorSettings& settings,
                    int kd,
                    int s,
                    const Eigen::Matrix3d& R,
                    const Eigen::Vector3d& t,
                    SourceEval& src,
                    PairEval* out);

/** True when the pairs vector matches the input and settings. */
inline bool
pairsMatch(const FactorInput& in, const std::vector<FactorPair>& pairs, int kd)
{
  return in.active_source
         && pairs.size() == in.active_source->size() * static_cast<std::size_t>(kd);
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
FixedPointSystem linearizeFixedPoint(const FactorInput& input,
                                     const std::vector<FactorPair>& pairs,
                                     const FactorSettings& settings,
                                     const Eigen::Matrix4d& T,
                                     bool exact = true);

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
  const Eigen::Matrix3d Y = GR * T.topLeftCorner<3, 3>().transpose()
                            + Gt * T.topRightCorner<3, 1>().transpose();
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
bool refineFixedPoint(const FactorInput& input,
                      const std::vector<FactorPair>& pairs,
                      const FactorSettings& settings,
                      Eigen::Matrix4d& T,
                      double step_tolerance = 1e-12,
                      int max_iterations = 30,
                      double* last_step = nullptr);

/** \brief Thresholds of ImplicitPoseGradient. */
struct ImplicitGradientSettings {
  double max_fixed_point_step = kMaxFixedPointStep; ///< see kMaxFixedPointStep
  double min_reciprocal_condition
      = kMinReciprocalCondition; ///< see kMinReciprocalCondition
  bool exact
      = true; ///< false: use the Gauss-Newton H as A (wrong; for comparisons only)
};

/** \brief Why an implicit gradient is or is not available. */
enum class GradientStatus {
  ok,            ///< usable
  invalid_input, ///< pairs do not match the input, or T is not a finite rigid transform
  ill_conditioned, ///< A is singular or its scaled reciprocal condition is below
                   ///< threshold
  not_converged    ///< the Gauss-Newton step at T is above max_fixed_point_step
};

/** \brief Human-readable status. */
const char* toString(GradientStatus status);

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
class ImplicitPoseGradient
{
public:
  /** \brief Gradients of a loss with respect to the parameters (one VJP). */
  struct Gradients {
    Eigen::VectorXd source_weights; ///< dL/dw^A, N entries
    Eigen::VectorXd target_weights; ///< dL/dw^B, M entries
    Eigen::VectorXd source_points;  ///< dL/da, 3N entries (x, y, z per point)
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
                       const ImplicitGradientSettings& gradient_settings
                       = ImplicitGradientSettings());

  /** \brief Whether the gradients are usable, and if not why. */
  GradientStatus status() const
  {
    return status_;
  }

  /** \brief status() == ok. */
  bool valid() const
  {
    return status_ == GradientStatus::ok;
  }

  /** \brief Reciprocal condition number of the Jacobi-scaled A (0 when singular). */
  double reciprocalCondition() const
  {
    return rcond_;
  }

  /** \brief Norm of the Gauss-Newton step -H^-1 g at T (infinity when not computed). */
  double fixedPointStep() const
  {
    return step_;
  }

  /** \brief A, H and g at T*. */
  const FixedPointSystem& system() const
  {
    return sys_;
  }

  /** \brief The adjoint lambda solving A^T lambda = dL/dxi. */
  Vector6d adjoint(const Vector6d& dL_dxi) const
  {
    if (!valid())
      return Vector6d::Zero();
    return lu_.transpose().solve(dL_dxi);
  }

  /** \brief dg/dw^A (6 x N): column i is beta_i. */
  Eigen::MatrixXd partialSourceWeights() const;

  /** \brief dg/dw^B (6 x M). Soft: sum_{i: j in N_i} w^A_i omega_ij rho_ij /
   * (tau (w^B_j)^2) (gamma_ij - beta_i); hard: sum_{i: nn(i) = j} w^A_i gamma_i. */
  Eigen::MatrixXd partialTargetWeights() const;

  /** \brief dg/da (6 x 3N), covariances held fixed: for point i,
   * w^A_i sum_j omega_ij [G_ij + (gamma_ij - beta_i) d_ij^T / (tau w^B_j rho_ij)] R,
   * G_ij = [[M_ij d_ij]x + [p_i]x M_ij; M_ij]. */
  Eigen::MatrixXd partialSourcePoints() const;

  /** \brief d xi* / d w^A = -A^-1 dg/dw^A (6 x N). */
  Eigen::MatrixXd poseJacobianSourceWeights() const;

  /** \brief d xi* / d w^B = -A^-1 dg/dw^B (6 x M). */
  Eigen::MatrixXd poseJacobianTargetWeights() const;

  /** \brief d xi* / d a = -A^-1 dg/da (6 x 3N). */
  Eigen::MatrixXd poseJacobianSourcePoints() const;

  /** \brief The same three Jacobians written into out, whose storage is reused when it
   * already has the size: a caller that differentiates alignment after alignment (the
   * PCL class keeps its Jacobians) allocates no 6 x N matrix per call. */
  void poseJacobianSourceWeights(Eigen::MatrixXd& out) const;
  void poseJacobianTargetWeights(Eigen::MatrixXd& out) const;
  void poseJacobianSourcePoints(Eigen::MatrixXd& out) const;

  /** \brief dL/d(parameters) = -lambda^T dg/d(parameters), A^T lambda = dL/dxi,
   * in one pass over the pairs, without forming any Jacobian.
   * \param[in] dL_dxi gradient of the loss with respect to the left perturbation of T*
   * \param[in] with_points false: skip dL/da (source_points is then left empty) */
  Gradients vectorJacobianProduct(const Vector6d& dL_dxi,
                                  bool with_points = true) const;

private:
  /** The partial derivatives, written into out (resized, then filled). */
  void partialSourceWeights(Eigen::MatrixXd& out) const;
  void partialTargetWeights(Eigen::MatrixXd& out) const;
  void partialSourcePoints(Eigen::MatrixXd& out) const;

  /** partial <- -A^-1 partial, in place: the pose Jacobian from a partial derivative of
   * the gradient; zero when A is singular. */
  void toPoseJacobian(Eigen::MatrixXd& partial) const;

  Eigen::Index sourceSize() const
  {
    return in_.source_points ? static_cast<Eigen::Index>(in_.source_points->size()) : 0;
  }

  Eigen::Index targetSize() const
  {
    return in_.target_points ? static_cast<Eigen::Index>(in_.target_points->size()) : 0;
  }

  /** Calls f(source, pairs) for every active source at T*, in parallel; f may
   * write only to per-source or per-slot storage. */
  template <typename F> void forEachSource(F&& f) const;

  /** d g / d w^B_j restricted to the pair (i, j). */
  Vector6d targetWeightTerm(const detail::SourceEval& src,
                            const detail::PairEval& e) const;

  /** d g / d a_i (6 x 3). */
  Eigen::Matrix<double, 6, 3> pointTerm(const detail::SourceEval& src,
                                        const detail::PairEval* ev) const;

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
