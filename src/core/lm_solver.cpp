// Levenberg-Marquardt on SE(3) with the cycle freeze (core/lm_solver.h).
#include <pcl_wgicp/core/lm_solver.h>

#include <pcl_wgicp/core/se3.h>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

const char*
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

bool
stepWithinEpsilon(const Eigen::Matrix4d& T_old,
                  const Eigen::Matrix4d& T_new,
                  double rotation_epsilon,
                  double translation_epsilon)
{
  const Eigen::Matrix4d diff = (T_new - T_old).cwiseAbs();
  return diff.topLeftCorner<3, 3>().maxCoeff() < rotation_epsilon
         && diff.topRightCorner<3, 1>().maxCoeff() < translation_epsilon;
}

Vector6d
priorResidual(const Eigen::Matrix4d& T, const Eigen::Matrix4d& mean)
{
  Vector6d r;
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Eigen::Matrix3d R_mean = mean.topLeftCorner<3, 3>();
  r.head<3>() = logSO3(R * R_mean.transpose());
  r.tail<3>() = T.topRightCorner<3, 1>() - mean.topRightCorner<3, 1>();
  return r;
}

namespace
{

/** The motion prior r^T W r: its cost and its Gauss-Newton terms at T. Under the
 * left perturbation Exp(xi) T = (exp(omega) R, exp(omega) t + v), r moves by
 * J xi with J = [[I, 0], [-[t]x, I]] to first order (the rotation block is the
 * identity up to O(|r_rot|), the prior being centred near the guess). */
struct MotionPrior {
  Matrix6d W = Matrix6d::Zero();
  Eigen::Matrix4d mean = Eigen::Matrix4d::Identity();
  bool on = false;

  double cost(const Eigen::Matrix4d& T) const
  {
    if (!on)
      return 0.0;
    const Vector6d r = priorResidual(T, mean);
    return r.dot(W * r);
  }

  void addTo(const Eigen::Matrix4d& T, LinearSystem& sys) const
  {
    if (!on)
      return;
    const Vector6d r = priorResidual(T, mean);
    Matrix6d J = Matrix6d::Identity();
    J.bottomLeftCorner<3, 3>() = -skew(Eigen::Vector3d(T.topRightCorner<3, 1>()));
    sys.H.noalias() += J.transpose() * W * J;
    sys.g.noalias() += J.transpose() * (W * r);
    sys.cost += r.dot(W * r);
  }
};

} // namespace

LmResult
solveLevenbergMarquardt(WgicpFactor& factor,
                        const Eigen::Matrix4d& guess,
                        const LmSettings& settings)
{
  LmResult result;
  Eigen::Matrix4d T = guess;
  double lambda = settings.initial_lambda;
  result.status = LmStatus::max_iterations;
  std::vector<std::uint64_t> seen; // neighbour-set signatures, one per linearisation
  MotionPrior prior;
  prior.mean = settings.prior_mean;

  for (int iter = 0; iter < settings.max_iterations; ++iter) {
    LinearSystem sys = factor.linearize(T);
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
    if (iter == 0 && settings.prior_weight > 0.0) {
      // The prior's weight, fixed for the solve: alpha times the data's mean
      // information per rotation and per translation direction at the guess.
      const double rr = sys.H.topLeftCorner<3, 3>().trace() / 3.0;
      const double tt = sys.H.bottomRightCorner<3, 3>().trace() / 3.0;
      prior.W.topLeftCorner<3, 3>().diagonal().setConstant(settings.prior_weight * rr);
      prior.W.bottomRightCorner<3, 3>().diagonal().setConstant(settings.prior_weight
                                                               * tt);
      prior.on = prior.W.allFinite() && rr > 0.0 && tt > 0.0;
      if (prior.on)
        result.prior_information = prior.W;
    }
    prior.addTo(T, sys);
    if (settings.freeze_on_cycle && !result.neighbours_frozen) {
      // The same sets as the previous linearisation is progress on one set; the
      // sets of an earlier one again is a cycle.
      const std::uint64_t signature = factor.neighbourSignature();
      if (seen.size() >= 2 && signature != seen.back()
          && std::find(seen.begin(), seen.end() - 1, signature) != seen.end() - 1) {
        factor.freezeNeighbours();
        result.neighbours_frozen = true;
        result.frozen_at = iter + 1;
      }
      seen.push_back(signature);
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
        const double cost = factor.evaluate(T_new) + prior.cost(T_new);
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
