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
 */
#pragma once

#include <pcl_wgicp/core/se3.h>
#include <pcl_wgicp/core/wgicp_factor.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <cmath>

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
};

enum class LmStatus {
  converged,               ///< the last step met both epsilons
  max_iterations,          ///< iteration limit hit without meeting them
  too_few_correspondences, ///< fewer than min_pairs correspondences at some pose
  numerical_failure        ///< a non-finite cost or system
};

/** \brief Human-readable status. */
inline const char*
toString(LmStatus status)
{
  switch (status) {
  case LmStatus::converged:
    return "converged";
  case LmStatus::max_iterations:
    return "iteration limit reached without convergence";
  case LmStatus::too_few_correspondences:
    return "too few correspondences";
  case LmStatus::numerical_failure:
    return "numerical failure (non-finite cost or system)";
  }
  return "unknown";
}

struct LmResult {
  Eigen::Matrix4d transformation = Eigen::Matrix4d::Identity();
  LmStatus status = LmStatus::max_iterations;
  int iterations = 0;
  LinearSystem last_system; ///< Gauss-Newton system of the last linearisation
  Vector6d last_step = Vector6d::Zero(); ///< the last accepted step (xi)
  double final_cost = 0.0;
};

/** \brief True when T_new - T_old is within the PCL-style epsilons. */
inline bool
stepWithinEpsilon(const Eigen::Matrix4d& T_old,
                  const Eigen::Matrix4d& T_new,
                  double rotation_epsilon,
                  double translation_epsilon)
{
  const Eigen::Matrix4d diff = (T_new - T_old).cwiseAbs();
  return diff.topLeftCorner<3, 3>().maxCoeff() < rotation_epsilon
         && diff.topRightCorner<3, 1>().maxCoeff() < translation_epsilon;
}

/** \brief Minimise a factor's cost from an initial pose.
 * \param[in] factor anything with linearize(T) -> LinearSystem and evaluate(T) ->
 * double \param[in] guess initial pose (target <- source) \param[in] settings iteration
 * limits and tolerances
 */
template <typename Factor>
LmResult
solveLevenbergMarquardt(Factor& factor,
                        const Eigen::Matrix4d& guess,
                        const LmSettings& settings)
{
  LmResult result;
  Eigen::Matrix4d T = guess;
  double lambda = settings.initial_lambda;
  result.status = LmStatus::max_iterations;

  for (int iter = 0; iter < settings.max_iterations; ++iter) {
    const LinearSystem sys = factor.linearize(T);
    result.last_system = sys;
    result.iterations = iter + 1;
    if (sys.num_pairs < settings.min_pairs) {
      result.status = LmStatus::too_few_correspondences;
      break;
    }
    if (!std::isfinite(sys.cost) || !sys.H.allFinite() || !sys.g.allFinite()) {
      result.status = LmStatus::numerical_failure;
      break;
    }

    bool accepted = false;
    Eigen::Matrix4d T_new = T;
    Vector6d step = Vector6d::Zero();
    // Floor for the damping diagonal so that directions H does not see (a
    // degenerate scene) still get damped.
    const Vector6d diag
        = sys.H.diagonal().cwiseMax(1e-9 * std::max(1.0, sys.H.diagonal().maxCoeff()));
    for (int inner = 0; inner < settings.max_inner_iterations; ++inner) {
      Matrix6d A = sys.H;
      A.diagonal() += lambda * diag;
      step = A.ldlt().solve(-sys.g);
      if (step.allFinite()) {
        T_new = leftPerturb(step, T);
        const double cost = factor.evaluate(T_new);
        if (std::isfinite(cost) && cost <= sys.cost) {
          accepted = true;
          result.final_cost = cost;
          lambda = std::max(lambda / 10.0, 1e-12);
          break;
        }
      }
      lambda *= 10.0;
    }
    if (!accepted) {
      // No damped step lowers the cost: T is a stationary point for the
      // correspondences found at T itself, i.e. a fixed point of the algorithm.
      result.final_cost = sys.cost;
      result.last_step.setZero();
      result.status = LmStatus::converged;
      break;
    }
    result.last_step = step;
    const bool done = stepWithinEpsilon(
        T, T_new, settings.rotation_epsilon, settings.translation_epsilon);
    T = T_new;
    if (done) {
      result.status = LmStatus::converged;
      break;
    }
  }
  result.transformation = T;
  return result;
}

} // namespace core
} // namespace pcl_wgicp
