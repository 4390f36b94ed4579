/**
 * WeightedGeneralizedIterativeClosestPoint: a drop-in replacement for
 * pcl::GeneralizedIterativeClosestPoint that accepts per-point weights, drops
 * the lowest-weighted points, optionally uses soft (differentiable)
 * correspondences, solves with Levenberg-Marquardt on SE(3) and can
 * differentiate its result with respect to the weights.
 *
 * The class is a thin PCL adapter around core::WeightedGicp
 * (core/weighted_gicp.h), which is compiled once in the library: the adapter
 * turns clouds into the core's arrays, picks up a `weight` field and maps
 * results and errors to PCL's conventions.
 *
 * Point types, the PCL way: the library is pre-compiled for pcl::PointXYZ,
 * pcl::PointXYZI, pcl_wgicp::PointXYZW and pcl_wgicp::PointXYZIW (Scalar float
 * and double; PCL_WGICP_INSTANTIATE_ALL below). For those, this header only
 * declares the class (extern template) and no template body is compiled in
 * your translation unit. For any other point type with x, y, z, also include
 * <pcl_wgicp/impl/wgicp.hpp> (or define PCL_NO_PRECOMPILE before including
 * PCL headers): the class is then instantiated in your translation unit.
 * Register your type with POINT_CLOUD_REGISTER_POINT_STRUCT as for any PCL
 * algorithm; a float field named `weight` is picked up as the weight.
 */
#pragma once

#include <pcl_wgicp/core/weighted_gicp.h>
#include <pcl_wgicp/lazy_kdtree.h>
#include <pcl_wgicp/point_types.h>

#include <pcl/registration/icp.h>

#include <Eigen/Core>

#include <limits>
#include <memory>
#include <vector>

namespace pcl_wgicp
{

/** \brief Weighted, differentiable Generalized-ICP.
 *
 * With no weights, no rejection and one correspondence per point
 * (the defaults) it computes what pcl::GeneralizedIterativeClosestPoint
 * computes, with the same public API and defaults, several times faster.
 *
 * \tparam PointSource source point type
 * \tparam PointTarget target point type
 * \tparam Scalar precision of the transformation (the solver always uses double)
 */
template <typename PointSource, typename PointTarget, typename Scalar = float>
class WeightedGeneralizedIterativeClosestPoint
    : public pcl::IterativeClosestPoint<PointSource, PointTarget, Scalar>
{
public:
  using Base = pcl::IterativeClosestPoint<PointSource, PointTarget, Scalar>;
  using Registration = pcl::Registration<PointSource, PointTarget, Scalar>;
  using Base::converged_;
  using Base::corr_dist_threshold_;
  using Base::final_transformation_;
  using Base::getClassName;
  using Base::indices_;
  using Base::inlier_threshold_;
  using Base::input_;
  using Base::max_iterations_;
  using Base::min_number_correspondences_;
  using Base::nr_iterations_;
  using Base::previous_transformation_;
  using Base::reg_name_;
  using Base::target_;
  using Base::transformation_;
  using Base::transformation_epsilon_;
  using Base::tree_;
  using Base::tree_reciprocal_;
  using Base::update_visualizer_;

  using PointCloudSource = pcl::PointCloud<PointSource>;
  using PointCloudSourcePtr = typename PointCloudSource::Ptr;
  using PointCloudSourceConstPtr = typename PointCloudSource::ConstPtr;

  using PointCloudTarget = pcl::PointCloud<PointTarget>;
  using PointCloudTargetPtr = typename PointCloudTarget::Ptr;
  using PointCloudTargetConstPtr = typename PointCloudTarget::ConstPtr;

  using PointIndicesPtr = pcl::PointIndices::Ptr;
  using PointIndicesConstPtr = pcl::PointIndices::ConstPtr;

  using MatricesVector
      = std::vector<Eigen::Matrix3d, Eigen::aligned_allocator<Eigen::Matrix3d>>;
  using MatricesVectorPtr = pcl::shared_ptr<MatricesVector>;
  using MatricesVectorConstPtr = pcl::shared_ptr<const MatricesVector>;

  using InputKdTree = typename Registration::KdTree;
  using InputKdTreePtr = typename Registration::KdTreePtr;

  using Ptr = pcl::shared_ptr<
      WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>>;
  using ConstPtr = pcl::shared_ptr<
      const WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>>;

  using Vector3 = typename Eigen::Matrix<Scalar, 3, 1>;
  using Vector4 = typename Eigen::Matrix<Scalar, 4, 1>;
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix3 = typename Eigen::Matrix<Scalar, 3, 3>;
  using Matrix4 = typename Base::Matrix4;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;
  using AngleAxis = typename Eigen::AngleAxis<Scalar>;
  using WeightCloud = pcl::PointCloud<PointWeight>;
  /** \brief A kd-tree over one cloud that can be shared
   * (PointWeightEstimation::getSearchTree). */
  using SearchTreeConstPtr = std::shared_ptr<const core::KdTree>;

  /** \brief Empty constructor, with pcl::GeneralizedIterativeClosestPoint's
   * defaults: k = 20, epsilon 1e-3, rotation epsilon 2e-3, 200 iterations,
   * transformation epsilon 5e-4, max correspondence distance 5 m, 20 optimizer
   * iterations. */
  WeightedGeneralizedIterativeClosestPoint();
  /** \brief Defined with the template bodies (impl/wgicp.hpp), not inline: a
   * translation unit that destroys a pre-compiled registration then instantiates
   * nothing of PCL's pcl::IterativeClosestPoint base (an inline destructor would need
   * its virtual table, and with it all of ICP's virtual functions). */
  ~WeightedGeneralizedIterativeClosestPoint() override;

  /** \brief Provide the source cloud. Resets the source covariances, weights
   * and search tree (set them after the cloud). */
  void setInputSource(const PointCloudSourceConstPtr& cloud) override;

  /** \brief Provide the target cloud. Resets the target covariances and weights. */
  void setInputTarget(const PointCloudTargetConstPtr& target) override;

  /** \brief Provide precomputed source covariances, one per source point
   * (indexed like the cloud), e.g. from PointWeightEstimation::getCovariances. */
  inline void setSourceCovariances(const MatricesVectorPtr& covariances)
  {
    core_.source().covariances = covariances;
    core_.source().covariances_partial = false;
  }

  /** \brief Provide precomputed target covariances, one per target point. */
  inline void setTargetCovariances(const MatricesVectorPtr& covariances)
  {
    core_.target().covariances = covariances;
    core_.target().covariances_partial = false;
  }

  /** \brief The source covariances in use. When align computed them (none were
   * given), only the points that took part have one: with rejection the rejected
   * points' entries are NaN (each alignment computes those it needs). */
  inline MatricesVectorPtr getSourceCovariances() const
  {
    return core_.source().covariances;
  }

  /** \brief The target covariances in use (as getSourceCovariances: computed by
   * align only for the targets not rejected, NaN for the others). */
  inline MatricesVectorPtr getTargetCovariances() const
  {
    return core_.target().covariances;
  }

  /** \brief Per-point source weights in [0, 1], one per source point. */
  void setSourceWeights(const WeightCloud::ConstPtr& weights);
  /** \brief Per-point source weights in [0, 1], one per source point. */
  void setSourceWeights(std::vector<float> weights);
  /** \brief Per-point target weights in [0, 1], one per target point. */
  void setTargetWeights(const WeightCloud::ConstPtr& weights);
  /** \brief Per-point target weights in [0, 1], one per target point. */
  void setTargetWeights(std::vector<float> weights);
  /** \brief Forget explicit source weights (the `weight` field, if any, or 1 is used).
   */
  inline void clearSourceWeights()
  {
    core_.source().user_weights.reset();
  }
  /** \brief Forget explicit target weights. */
  inline void clearTargetWeights()
  {
    core_.target().user_weights.reset();
  }

  /** \brief Fraction r in [0, 1) of the lowest-weighted points of each cloud
   * dropped before aligning (ties broken by index; covariances still come from
   * the full clouds, and are computed only for the points kept). Default 0. */
  inline void setRejectionRatio(double ratio)
  {
    core_.settings().rejection_ratio = ratio;
  }
  inline double getRejectionRatio() const
  {
    return core_.settings().rejection_ratio;
  }

  /** \brief Adaptive rejection: each cloud also drops its points weighted below
   * threshold (in [0, 1); default 0 = off), so a frame drops
   * max(getRejectionRatio(), its fraction below the threshold), at most
   * core::kMaxAdaptiveRejection (90 %) of its points. Without weights (all 1)
   * nothing is dropped by it. */
  inline void setRejectionThreshold(double threshold)
  {
    core_.settings().rejection_threshold = threshold;
  }
  inline double getRejectionThreshold() const
  {
    return core_.settings().rejection_threshold;
  }

  /** \brief Motion prior around the guess given to align() (e.g. a constant-velocity
   * prediction): alpha >= 0 (default 0 = off) adds r^T W r to the cost, r the
   * rotation (log, radians) and translation (metres) from the guess, W = alpha times
   * the data's mean information per rotation and per translation direction at the
   * guess. Directions the scene constrains well barely move; weakly constrained ones
   * (a corridor's axis, a straight road) stay near the guess. getFinalHessian() stays
   * the data's; computeGradients() refuses a pose estimated with a prior. */
  inline void setMotionPrior(double alpha)
  {
    core_.settings().motion_prior = alpha;
  }
  inline double getMotionPrior() const
  {
    return core_.settings().motion_prior;
  }

  /** \brief Number k_d of target neighbours per source point: 1 (default) is
   * GICP's hard nearest neighbour, >= 2 the paper's soft correspondences. */
  inline void setSoftCorrespondences(int k_d)
  {
    core_.settings().soft_correspondences = k_d;
  }
  inline int getSoftCorrespondences() const
  {
    return core_.settings().soft_correspondences;
  }

  /** \brief Softmax temperature tau in metres for soft correspondences (default 1). */
  inline void setSoftCorrespondenceScale(double tau)
  {
    core_.settings().tau = tau;
  }
  inline double getSoftCorrespondenceScale() const
  {
    return core_.settings().tau;
  }

  /** \brief Threads; 0 (default) uses all cores. Results are identical
   * for any thread count. */
  inline void setNumberOfThreads(unsigned int nr_threads = 0)
  {
    core_.settings().threads = nr_threads;
  }
  inline unsigned int getNumberOfThreads() const
  {
    return core_.settings().threads;
  }

  /** \brief Estimate a rigid transformation for fixed correspondences
   * (cloud_src[indices_src[i]] <-> cloud_tgt[indices_tgt[i]]) by minimising the
   * GICP cost with the current covariances; the pcl::GICP entry point,
   * solved here with Levenberg-Marquardt.
   * \param[in,out] transformation_matrix initial guess in, estimate out */
  void estimateRigidTransformationBFGS(const PointCloudSource& cloud_src,
                                       const pcl::Indices& indices_src,
                                       const PointCloudTarget& cloud_tgt,
                                       const pcl::Indices& indices_tgt,
                                       Matrix4& transformation_matrix);

  /** \brief The Mahalanobis matrix M_i of the i-th source point of the last
   * alignment (identity when it had no correspondence). */
  inline const Eigen::Matrix3d& mahalanobis(std::size_t index) const
  {
    assert(index < mahalanobis_.size());
    return mahalanobis_[index];
  }

  /** \brief Derivative of the cost with respect to the rotation (pcl::GICP API).
   * \param[in] x the state (tx, ty, tz, roll, pitch, yaw)
   * \param[in] dCost_dR_T the derivative of the cost with respect to R^T
   * \param[out] g its effect on the rotation part of the gradient */
  void computeRDerivative(const Vector6d& x,
                          const Eigen::Matrix3d& dCost_dR_T,
                          Vector6d& g) const;

  /** \brief Rotation epsilon: max change of a rotation-matrix entry at convergence
   * (2e-3). */
  inline void setRotationEpsilon(double epsilon)
  {
    core_.settings().rotation_epsilon = epsilon;
  }
  inline double getRotationEpsilon() const
  {
    return core_.settings().rotation_epsilon;
  }

  /** \brief Number of neighbours used for the covariances (default 20). */
  void setCorrespondenceRandomness(int k)
  {
    core_.settings().covariance_neighbours = k;
  }
  int getCorrespondenceRandomness() const
  {
    return core_.settings().covariance_neighbours;
  }

  /** \brief Damped trial steps per linearisation (default 20). */
  void setMaximumOptimizerIterations(int max)
  {
    core_.settings().max_inner_iterations = max;
  }
  int getMaximumOptimizerIterations() const
  {
    return core_.settings().max_inner_iterations;
  }

  /** \brief Translation gradient tolerance (default 1e-2). Kept for API
   * compatibility; the LM solver stops on the step criteria. */
  void setTranslationGradientTolerance(double tolerance)
  {
    translation_gradient_tolerance_ = tolerance;
  }
  double getTranslationGradientTolerance() const
  {
    return translation_gradient_tolerance_;
  }

  /** \brief Rotation gradient tolerance (default 1e-2). Kept for API compatibility. */
  void setRotationGradientTolerance(double tolerance)
  {
    rotation_gradient_tolerance_ = tolerance;
  }
  double getRotationGradientTolerance() const
  {
    return rotation_gradient_tolerance_;
  }

  /** \brief The covariance regularisation epsilon (default 1e-3). */
  inline void setCovarianceEpsilon(double epsilon)
  {
    core_.settings().covariance_epsilon = epsilon;
  }
  inline double getCovarianceEpsilon() const
  {
    return core_.settings().covariance_epsilon;
  }

  /** \brief 6x6 information matrix (Gauss-Newton Hessian) of the last
   * alignment, ordering (rx, ry, rz, tx, ty, tz), left perturbation,
   * evaluated at the last linearisation (within the convergence tolerance of
   * the optimum). */
  inline const Matrix6d& getFinalHessian() const
  {
    return final_hessian_;
  }

  /** \brief Original source indices that took part in the last alignment
   * (finite, in the indices, not rejected). */
  inline const std::vector<int>& getActiveSourceIndices() const
  {
    return core_.source().active;
  }

  /** \brief Target indices that took part in the last alignment. */
  inline const std::vector<int>& getActiveTargetIndices() const
  {
    return core_.target().active;
  }

  /** \brief Why the last alignment stopped. */
  inline core::LmStatus getSolverStatus() const
  {
    return solver_status_;
  }

  /** \brief True when the last alignment's hard correspondences cycled (no
   * fixed point of the nearest-neighbour search exists there) and it converged
   * on the neighbour sets frozen at the cycle; hasConverged() is then true, the
   * pose is that frozen set's optimum, and computeGradients() differentiates it
   * with the set held fixed. */
  inline bool getNeighboursFrozen() const
  {
    return neighbours_frozen_;
  }

  /** \brief Align, see pcl::Registration::align (resets hasConverged first). */
  inline void align(PointCloudSource& output)
  {
    align(output, Matrix4::Identity());
  }

  /** \brief Align from an initial guess, see pcl::Registration::align. */
  inline void align(PointCloudSource& output, const Matrix4& guess)
  {
    converged_ = false;
    solver_status_ = core::LmStatus::numerical_failure;
    neighbours_frozen_ = false;
    Registration::align(output, guess);
  }

  /** \brief Make the current source the target and the target the source,
   * keeping both clouds' kd-trees, covariances and weights (requires
   * PointSource == PointTarget). For odometry: after align(scan_k ->
   * scan_{k-1}), swapSourceAndTarget() then setInputSource(scan_{k+1}) makes
   * scan_k the target without rebuilding its tree or covariances; the result
   * equals a fresh registration. Explicit source indices (setIndices) stay as
   * they are. Does nothing (PCL_ERROR) unless both clouds are set. */
  void swapSourceAndTarget();

  /** \brief Use a kd-tree already built over the source cloud (e.g.
   * PointWeightEstimation::getSearchTree, built from the same cloud), so the
   * cloud gets no second tree. Set it after setInputSource; align checks its
   * size against the cloud. */
  inline void setSourceSearchTree(const SearchTreeConstPtr& tree)
  {
    core_.source().tree = tree;
  }
  /** \brief Use a kd-tree already built over the target cloud (see
   * setSourceSearchTree). */
  inline void setTargetSearchTree(const SearchTreeConstPtr& tree)
  {
    core_.target().tree = tree;
  }
  /** \brief The source kd-tree in use (null until align built or was given one). */
  inline SearchTreeConstPtr getSourceSearchTree() const
  {
    return core_.source().tree;
  }
  /** \brief The target kd-tree in use (null until align built or was given one). */
  inline SearchTreeConstPtr getTargetSearchTree() const
  {
    return core_.target().tree;
  }

  /** \brief The registration core (its cloud states and settings), read-only. */
  inline const core::WeightedGicp& getCore() const
  {
    return core_;
  }

  using Registration::getFitnessScore;
  /** \brief Mean squared distance from the aligned source to the target, as
   * pcl::Registration::getFitnessScore, through the fast kd-tree. */
  double getFitnessScore(double max_range = std::numeric_limits<double>::max());

  // ---- gradients of the estimated pose (docs/ARCHITECTURE.md §4;
  // impl/wgicp_gradients.hpp)

  /** \brief After align: compute the pose Jacobians by the implicit function
   * theorem (docs/DIFFERENTIABLE_GICP.md). The problem is re-linearised once at
   * the final transformation T* (fresh neighbour search), which fixes the
   * neighbour sets that are differentiated through.
   *
   * Returns false with a PCL_ERROR naming the reason, leaving zero Jacobians of
   * the right shape (never NaN), when: align() did not converge; the clouds
   * changed since; T* is not a finite rigid transform; the Gauss-Newton step
   * |H^-1 g| at T* exceeds core::kMaxFixedPointStep = 1e-6 (tighten
   * setTransformationEpsilon / setRotationEpsilon, e.g. to 1e-9); or the
   * fixed-point Jacobian A is ill-conditioned (reciprocal condition of the
   * Jacobi-scaled A below core::kMinReciprocalCondition = 1e-10). Use
   * Scalar = double for training: a float T* carries ~1e-7 rounding. */
  bool computeGradients();

  /** \brief d xi / d w^A (6 x N, N = source cloud size; zero columns for
   * points that did not take part). Valid after computeGradients(). */
  inline const Eigen::MatrixXd& getPoseJacobianSourceWeights() const
  {
    return jacobian_source_weights_;
  }

  /** \brief d xi / d w^B (6 x M, M = target cloud size). */
  inline const Eigen::MatrixXd& getPoseJacobianTargetWeights() const
  {
    return jacobian_target_weights_;
  }

  /** \brief d xi / d a (6 x 3N, x, y, z per source point, covariances held fixed). */
  inline const Eigen::MatrixXd& getPoseJacobianSourcePoints() const
  {
    return jacobian_source_points_;
  }

  /** \brief Gradients of a loss with respect to the weights. */
  struct WeightGradients {
    Eigen::VectorXd source; ///< dL/dw^A, indexed like the source cloud
    Eigen::VectorXd target; ///< dL/dw^B, indexed like the target cloud
    bool valid = false;     ///< false when the gradient is not available
  };

  /** \brief dL/dw for a loss with gradient dL_dT = dL/dT (4x4, entries of the
   * final transformation), without forming the Jacobians: one re-linearisation
   * at T*, one 6x6 adjoint solve A^T u = dL/dxi and one pass over the pairs.
   * Same validity checks as computeGradients(); when they fail, valid is false
   * and both vectors are zeros of the cloud sizes. */
  WeightGradients backpropagate(const Eigen::Matrix4d& dL_dT);

  /** \brief Norm of the Gauss-Newton step at T* found by the last
   * computeGradients()/backpropagate() (infinity when not reached). */
  inline double getGradientStepNorm() const
  {
    return core_.gradientStepNorm();
  }

  /** \brief Reciprocal condition number of the Jacobi-scaled fixed-point
   * Jacobian A of the last computeGradients()/backpropagate() (0 when not reached). */
  inline double getGradientReciprocalCondition() const
  {
    return core_.gradientReciprocalCondition();
  }

protected:
  /** \brief The registration itself (called by align). */
  void computeTransformation(PointCloudSource& output, const Matrix4& guess) override;

  /** \brief Fail the alignment: PCL_ERROR, not converged, finite final transform. */
  void fail(PointCloudSource& output, const Matrix4& guess, const char* reason);

  /** \brief Read new clouds into the core's states; copy PCL's settings to the core. */
  void syncCore();

  /** \brief The user's pcl::search trees, when they replace the default ones. */
  core::ExternalSearch externalSearch() const;

  /** \brief Whether the last align() left results the gradients can use. */
  bool gradientInputValid(const char* caller);

  double translation_gradient_tolerance_ = 1e-2; ///< pcl::GICP API only
  double rotation_gradient_tolerance_ = 1e-2;    ///< pcl::GICP API only
  core::WeightedGicp core_; ///< the registration, its settings and both cloud states

  // Results of the last alignment
  std::vector<Eigen::Matrix3d, Eigen::aligned_allocator<Eigen::Matrix3d>> mahalanobis_;
  Matrix6d final_hessian_ = Matrix6d::Zero();
  core::LmStatus solver_status_ = core::LmStatus::numerical_failure;
  bool neighbours_frozen_ = false;
  Eigen::MatrixXd jacobian_source_weights_;
  Eigen::MatrixXd jacobian_target_weights_;
  Eigen::MatrixXd jacobian_source_points_;

private:
  typename LazyKdTree<PointTarget>::Ptr default_target_tree_;
  typename LazyKdTree<PointSource>::Ptr default_source_tree_;
};

} // namespace pcl_wgicp

// The pre-compiled types (src/wgicp_*.cpp, tested in tests/test_wgicp_point_types.cpp).
#define PCL_WGICP_INSTANTIATE_ALL(MACRO)                                               \
  MACRO(pcl::PointXYZ, float)                                                          \
  MACRO(pcl::PointXYZ, double)                                                         \
  MACRO(pcl::PointXYZI, float)                                                         \
  MACRO(pcl::PointXYZI, double)                                                        \
  MACRO(pcl_wgicp::PointXYZW, float)                                                   \
  MACRO(pcl_wgicp::PointXYZW, double)                                                  \
  MACRO(pcl_wgicp::PointXYZIW, float)                                                  \
  MACRO(pcl_wgicp::PointXYZIW, double)

#if defined(PCL_NO_PRECOMPILE) || defined(PCL_WGICP_COMPILING_INSTANTIATIONS)
// Template bodies for any point type (and for the library's instantiation units).
#include <pcl_wgicp/impl/wgicp.hpp>
#else
// The common types are compiled into the library; do not instantiate them again.
#define PCL_WGICP_EXTERN_WGICP(T, S)                                                   \
  extern template class pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<T, T, S>;
PCL_WGICP_INSTANTIATE_ALL(PCL_WGICP_EXTERN_WGICP)
#undef PCL_WGICP_EXTERN_WGICP
#endif
