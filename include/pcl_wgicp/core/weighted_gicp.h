/**
 * The weighted, differentiable GICP registration, PCL-free and compiled once
 * in the library (src/core/weighted_gicp.cpp).
 *
 * It works on two core::CloudState (points as float xyz, covariances,
 * weights): it prepares them (kd-trees, covariances, effective weights,
 * rejection of the lowest-weighted points), minimises the weighted GICP cost
 * (core/wgicp_factor.h) with Levenberg-Marquardt (core/lm_solver.h), keeps the
 * final Hessian and differentiates the result (core/implicit_gradient.h).
 * pcl_wgicp::WeightedGeneralizedIterativeClosestPoint is a thin PCL adapter
 * around it.
 */
#pragma once

#include <pcl_wgicp/core/cloud_state.h>
#include <pcl_wgicp/core/lm_solver.h>
#include <pcl_wgicp/core/types.h>
#include <pcl_wgicp/core/wgicp_factor.h>

#include <Eigen/Core>

#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

class ImplicitPoseGradient;

/** \brief The most a weight threshold drops of a cloud (the fraction kept is at least
 * 1 - this), so that a frame the weights condemn still registers. */
constexpr double kMaxAdaptiveRejection = 0.9;

/** \brief Parameters of the registration, with pcl::GeneralizedIterativeClosestPoint's
 * defaults. */
struct WeightedGicpSettings {
  int covariance_neighbours = 20;    ///< k of the covariances
  double covariance_epsilon = 1e-3;  ///< smallest regularised eigenvalue
  double rotation_epsilon = 2e-3;    ///< convergence: max rotation-entry change
  double translation_epsilon = 5e-4; ///< convergence: max translation change, m
  int max_iterations = 200;          ///< outer LM iterations
  int max_inner_iterations = 20;     ///< damped trial steps per linearisation
  int min_correspondences = 4;       ///< fewer pairs (or active sources) fail
  double rejection_ratio = 0.0;      ///< fraction of lowest-weighted points dropped
  /** \brief Adaptive rejection: also drop the points weighted below this, so each
   * cloud drops max(rejection_ratio, its fraction below the threshold), at most
   * kMaxAdaptiveRejection of its points. In [0, 1); 0 = off. */
  double rejection_threshold = 0.0;
  /** \brief Motion prior weight alpha (core/lm_solver.h, LmSettings::prior_weight)
   * around the guess; 0 = off. */
  double motion_prior = 0.0;
  int soft_correspondences = 1;             ///< k_d
  double tau = 1.0;                         ///< softmax temperature, m
  double max_correspondence_distance = 5.0; ///< m
  unsigned int threads = 0;                 ///< threads, 0 = all cores
};

/** \brief Optional replacements for the built-in kd-tree searches (a PCL
 * search method the user installed). */
struct ExternalSearch {
  /** \brief Covariances of a cloud through another search; false when it
   * found fewer than k neighbours. */
  using Covariances = std::function<bool(Matrix3dVector& covariances)>;
  Covariances source_covariances; ///< empty: the source state's kd-tree
  Covariances target_covariances; ///< empty: the target state's kd-tree
  /** \brief Correspondence search over the targets flagged in is_active
   * (empty: the target state's kd-tree). */
  std::function<NeighbourSearch(const std::vector<char>& is_active)> target_search;
};

/** \brief Outcome of WeightedGicp::align. */
struct WeightedGicpResult {
  /** \brief Empty on success; else why the alignment could not run or failed. */
  std::string error;
  LmStatus status = LmStatus::numerical_failure;
  Eigen::Matrix4d transformation = Eigen::Matrix4d::Identity(); ///< target <- source
  int iterations = 0;
  Matrix6d hessian = Matrix6d::Zero(); ///< Gauss-Newton H of the last linearisation
  /** \brief M of the first pair of each active source (identity when it had
   * none), indexed like the source cloud. */
  Matrix3dVector mahalanobis;
  /** \brief The correspondences cycled and the pose is the optimum of a frozen
   * neighbour set, not a fixed point of the nearest-neighbour search
   * (core/lm_solver.h); implicit gradients use the frozen set. */
  bool neighbours_frozen = false;
};

/** \brief Weighted GICP on two cloud states. */
class WeightedGicp
{
public:
  /** \brief The settings, read at every align(). */
  WeightedGicpSettings& settings()
  {
    return settings_;
  }
  const WeightedGicpSettings& settings() const
  {
    return settings_;
  }

  /** \brief The source cloud's state. */
  CloudState& source()
  {
    return source_;
  }
  const CloudState& source() const
  {
    return source_;
  }
  /** \brief The target cloud's state. */
  CloudState& target()
  {
    return target_;
  }
  const CloudState& target() const
  {
    return target_;
  }

  /** \brief The source becomes the target and the target the source, with
   * their trees, covariances and weights (an odometry loop then resets only
   * the new source). Invalidates the last result for gradients. */
  void swapSourceAndTarget();

  /** \brief Replacement searches (a user's PCL search methods); default none. */
  void setExternalSearch(ExternalSearch search)
  {
    external_ = std::move(search);
  }

  /** \brief Register: prepare both states, solve from `guess`.
   * \param[in] guess initial pose, target <- source
   * \param[in] source_indices the source points that may take part */
  WeightedGicpResult align(const Eigen::Matrix4d& guess,
                           const std::vector<int>& source_indices);

  /** \brief Re-linearise at the (rigid) final pose T of a converged align(),
   * check the gradient is valid and call use(gradient, T). On failure
   * returns false and sets why. Fills gradientStepNorm / gradientReciprocalCondition.
   */
  bool implicitGradient(const Eigen::Matrix4d& T_final,
                        std::string& why,
                        const std::function<void(const ImplicitPoseGradient&,
                                                 const Eigen::Matrix4d&)>& use);

  /** \brief Forget the diagnostics of the last implicitGradient() (infinite step,
   * condition 0). */
  void resetGradientDiagnostics()
  {
    gradient_step_norm_ = std::numeric_limits<double>::infinity();
    gradient_reciprocal_condition_ = 0.0;
  }

  /** \brief The norm of the Gauss-Newton step of the last implicitGradient(). */
  double gradientStepNorm() const
  {
    return gradient_step_norm_;
  }
  /** \brief The reciprocal condition of the last implicitGradient(). */
  double gradientReciprocalCondition() const
  {
    return gradient_reciprocal_condition_;
  }

  /** \brief Mean squared distance of the transformed source points to their
   * nearest target within max_range (compared with the squared distance, as
   * pcl::Registration does); max double when there is none. Builds the
   * target tree if needed. */
  double fitnessScore(const KdTree::Points& source_points,
                      const Eigen::Matrix4f& T,
                      double max_range);

  /** \brief The thread count settings().threads stands for. */
  int effectiveThreads() const;

private:
  bool prepareTarget(std::string& error);
  bool prepareSource(const std::vector<int>& source_indices, std::string& error);
  /** Covariances of a cloud through the user's search method (all points). */
  bool externalCovariances(CloudState& cloud,
                           const std::function<bool(Matrix3dVector&)>& compute,
                           std::string& error) const;
  NeighbourSearch targetSearch() const;
  FactorInput factorInput() const;
  FactorSettings factorSettings() const;

  WeightedGicpSettings settings_;
  ExternalSearch external_;
  CloudState source_;
  CloudState target_;
  LmStatus last_status_ = LmStatus::numerical_failure;
  bool prior_on_ = false;              ///< the last align() used a motion prior
  std::vector<int> frozen_neighbours_; ///< of the last align(); empty: not frozen
  double gradient_step_norm_ = std::numeric_limits<double>::infinity();
  double gradient_reciprocal_condition_ = 0.0;
};

/** \brief Rigid transform for fixed correspondences source[indices_src[k]] <->
 * target[indices_tgt[k]] minimising the GICP cost with the given covariances
 * (unit weights), by Levenberg-Marquardt. Invalid or non-finite pairs are
 * skipped; a later pair of the same source replaces an earlier one.
 * \param[in,out] T initial guess in, estimate out (unchanged on failure) */
void estimateWithFixedCorrespondences(const KdTree::Points& source,
                                      const Matrix3dVector& source_covariances,
                                      const std::vector<int>& indices_src,
                                      const KdTree::Points& target,
                                      const Matrix3dVector& target_covariances,
                                      const std::vector<int>& indices_tgt,
                                      int max_iterations,
                                      Eigen::Matrix4d& T);

/** \brief pcl::GICP's rotation derivative: with R = Rz(x5) Ry(x4) Rx(x3),
 * g[3..5] = trace(dCost/dR^T dR/dx_k). g[0..2] are left unchanged. */
void eulerRotationGradient(const Vector6d& x,
                           const Eigen::Matrix3d& dCost_dR_T,
                           Vector6d& g);

} // namespace core
} // namespace pcl_wgicp
