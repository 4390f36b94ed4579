/**
 * Levenberg-Marquardt on SE(3) with left perturbations (docs/ARCHITECTURE.md §4).
 *
 * Each outer iteration re-linearises the objective (new correspondences,
 * omega and M at the current pose), then tries damped steps
 * delta = -(H + lambda diag H)^-1 g on the cached linearisation until one
 * lowers the cost (lambda shrinks) or the trial budget is spent (lambda grows).
 * Convergence follows pcl::GeneralizedIterativeClosestPoint's criteria: every
 * rotation-matrix entry changed by less than rotation_epsilon and every
 * translation entry by less than translation_epsilon in the last step.
 * Unlike PCL, reaching the iteration limit is reported as not converged.
 *
 * Hard correspondences can have no fixed point: the neighbour sets found at
 * the pose of one step move the pose to where other sets are found, and back
 * (a cycle). When a linearisation finds neighbour sets that an earlier,
 * non-consecutive linearisation found, the solver freezes them and converges
 * on that fixed set (LmResult::neighbours_frozen); the result is then the
 * optimum of the frozen set, where implicit gradients exist.
 */
#pragma once

#include <pcl_wgicp/core/types.h>
#include <pcl_wgicp/core/wgicp_factor.h>

#include <Eigen/Core>

namespace pcl_wgicp
{
namespace core
{

/** \brief Solver parameters, with pcl::GICP's defaults. */
struct LmSettings {
  int max_iterations = 200;          ///< outer iterations (re-linearisations)
  int max_inner_iterations = 20;     ///< damped trial steps per linearisation
  double rotation_epsilon = 2e-3;    ///< max |change| of a rotation-matrix entry
  double translation_epsilon = 5e-4; ///< max |change| of a translation entry, metres
  double initial_lambda = 1e-6;      ///< initial damping
  int min_pairs = 4;                 ///< fewer correspondences than this is a failure
  bool freeze_on_cycle = true;       ///< freeze the neighbour sets when they cycle
  /** \brief Motion prior weight alpha >= 0 (0 = off): adds r^T W r to the cost,
   * r = (log(R R_mean^T), t - t_mean), with W = alpha times the data's mean
   * information per direction at the first linearisation (rotation and
   * translation blocks separately: W_rr = alpha tr(H_rr)/3 I, W_tt = alpha
   * tr(H_tt)/3 I). Directions the data constrain much more strongly than the
   * mean times alpha barely feel it; weakly constrained ones stay near the mean. */
  double prior_weight = 0.0;
  /** \brief The prior's mean pose (the caller's guess). */
  Eigen::Matrix4d prior_mean = Eigen::Matrix4d::Identity();
};

enum class LmStatus {
  converged,               ///< the last step met both epsilons
  max_iterations,          ///< iteration limit hit without meeting them
  too_few_correspondences, ///< fewer than min_pairs correspondences at some pose
  numerical_failure        ///< a non-finite cost or system
};

/** \brief Human-readable status. */
const char* toString(LmStatus status);

struct LmResult {
  Eigen::Matrix4d transformation = Eigen::Matrix4d::Identity();
  LmStatus status = LmStatus::max_iterations;
  int iterations = 0;
  LinearSystem last_system; ///< Gauss-Newton system of the last linearisation
  Vector6d last_step = Vector6d::Zero(); ///< the last accepted step (xi)
  double final_cost = 0.0;
  /** \brief True when the neighbour sets cycled and the solver converged on
   * a frozen set (from iteration frozen_at on, 1-based). */
  bool neighbours_frozen = false;
  int frozen_at = 0;
  /** \brief The motion prior's information W (zero when the prior is off). */
  Matrix6d prior_information = Matrix6d::Zero();
};

/** \brief True when T_new - T_old is within the PCL-style epsilons. */
bool stepWithinEpsilon(const Eigen::Matrix4d& T_old,
                       const Eigen::Matrix4d& T_new,
                       double rotation_epsilon,
                       double translation_epsilon);

/** \brief The motion prior's residual r(T) = (log(R R_mean^T), t - t_mean). */
Vector6d priorResidual(const Eigen::Matrix4d& T, const Eigen::Matrix4d& mean);

/** \brief Minimise a factor's cost (plus the motion prior, when on) from an
 * initial pose. LmResult::last_system is the data's system alone.
 * \param[in,out] factor the objective; its neighbour sets are frozen if they cycle
 * \param[in] guess initial pose (target <- source)
 * \param[in] settings iteration limits and tolerances
 */
LmResult solveLevenbergMarquardt(WgicpFactor& factor,
                                 const Eigen::Matrix4d& guess,
                                 const LmSettings& settings);

} // namespace core
} // namespace pcl_wgicp
