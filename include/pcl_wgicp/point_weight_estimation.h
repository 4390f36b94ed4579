/**
 * PointWeightEstimation: per-point registration weights in [0, 1] from the
 * weight network (docs/ARCHITECTURE.md §4), as a pcl::Feature.
 *
 * The model's feature names say which neighbourhood its shape features come from
 * (core/point_features.h). A cell model (the default model, features cell_*) takes
 * the block of 1 m grid cells around each point (core/cell_neighbourhoods.h): no
 * k-NN search, so the weights cost a fraction of the k = 20 covariances, and the
 * registration then computes those only for the points the weights keep
 * (getCovariances() and getSearchTree() are null). A nearest-neighbour model finds
 * every point's k nearest neighbours (core::KdTree) and computes their covariance
 * with core::computeCovariances, the very routine the registration uses; the
 * GICP-regularised covariances and the tree are kept, so they can go straight to
 * the registration and nothing is computed twice. Either way the network then runs
 * over all valid indexed points at once:
 *
 * \code
 * pcl_wgicp::PointWeightEstimation<pcl::PointXYZ> est;
 * est.setInputCloud(cloud);
 * est.setModel("wgicp_default.wgnn"); // or a core::Model; see model_path.h
 * pcl::PointCloud<pcl_wgicp::PointWeight> weights;
 * est.compute(weights);
 * reg.setInputSource(cloud);
 * reg.setSourceCovariances(est.getCovariances());
 * reg.setSourceSearchTree(est.getSearchTree());  // the cloud's only kd-tree
 * reg.setSourceWeights(weights.makeShared());
 * \endcode
 */
#pragma once

#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/core/model_io.h>
#include <pcl_wgicp/core/point_features.h>
#include <pcl_wgicp/core/weight_network.h>
#include <pcl_wgicp/point_types.h>

#include <pcl/features/feature.h>
#include <pcl/point_types.h>

#include <memory>
#include <string>
#include <vector>

namespace pcl_wgicp
{

/** \brief Per-point weights from the PointNet-style weight network.
 *
 * Invalid (non-finite) input points get a NaN weight and make the output
 * is_dense = false. Neighbourhoods come from the input cloud itself (as in the
 * registration); setSearchSurface, setSearchMethod and setRadiusSearch are not
 * used. The network sees all valid indexed points together: the global feature is
 * max-pooled over them. By default the network's outputs then go through the
 * rejection transform they were trained with, w' = sigmoid((w - mean w) / std w)
 * over the cloud (setWeightNormalization): below-average points get weights
 * towards 0, above-average ones towards 1.
 *
 * \tparam PointInT input point type with x, y, z (intensity is used when the
 *         model asks for it)
 * \tparam PointOutT output point type with a float `weight` field; fields it
 *         shares with PointInT (x, y, z, intensity) are copied
 */
template <typename PointInT, typename PointOutT = PointWeight>
class PointWeightEstimation : public pcl::Feature<PointInT, PointOutT>
{
public:
  using Ptr = std::shared_ptr<PointWeightEstimation<PointInT, PointOutT>>;
  using ConstPtr = std::shared_ptr<const PointWeightEstimation<PointInT, PointOutT>>;
  using PointCloudIn = typename pcl::Feature<PointInT, PointOutT>::PointCloudIn;
  using PointCloudOut = typename pcl::Feature<PointInT, PointOutT>::PointCloudOut;
  /** \brief The covariance container of pcl::GeneralizedIterativeClosestPoint. */
  using MatricesVector = core::Matrix3dVector;
  using MatricesVectorPtr = std::shared_ptr<MatricesVector>;
  using MatricesVectorConstPtr = std::shared_ptr<const MatricesVector>;
  /** \brief The kd-tree type the registration accepts (setSourceSearchTree). */
  using SearchTreeConstPtr = std::shared_ptr<const core::KdTree>;

  /** \brief k = 20 neighbours, covariance epsilon 1e-3 (the registration's
   * defaults), one thread, no model yet. */
  PointWeightEstimation();

  /** \brief Leaves the large working buffers to the next estimator created on this
   * thread (core/estimator_buffers.h), so estimators built inside a loop cost what a
   * reused one costs. */
  ~PointWeightEstimation() override;

  PointWeightEstimation(const PointWeightEstimation&) = default;
  PointWeightEstimation(PointWeightEstimation&&) = default;
  PointWeightEstimation& operator=(const PointWeightEstimation&) = default;
  PointWeightEstimation& operator=(PointWeightEstimation&&) = default;

  /** \brief Use a model already in memory (validated; throws core::ModelError). */
  void setModel(const core::Model& model);

  /** \brief Load a model file, resolved by resolveModelPath() (a path, or a name in
   * $PCL_WGICP_MODEL_DIR or the installed models; empty = the default model).
   * Throws core::ModelError with the file and what is wrong. */
  void setModel(const std::string& path);

  /** \brief Whether a model is set. Without one, compute() first tries the default
   * model (resolveModelPath()) and fails with PCL_ERROR if there is none: weights
   * are never made up from an untrained network. */
  bool hasModel() const
  {
    return has_model_;
  }

  /** \brief The model in use (valid when hasModel()). */
  const core::Model& getModel() const
  {
    return model_;
  }

  /** \brief Number of neighbours of each covariance, the point itself included
   * (default 20; at least 3). */
  void setKSearch(int k)
  {
    this->k_ = k;
  }

  /** \brief The smallest eigenvalue of the regularised GICP covariances
   * (default 1e-3, as in pcl::GeneralizedIterativeClosestPoint). */
  void setCovarianceEpsilon(double epsilon)
  {
    epsilon_ = epsilon;
  }

  /** \brief The covariance epsilon. */
  double getCovarianceEpsilon() const
  {
    return epsilon_;
  }

  /** \brief Threads for the neighbourhoods and the network; 0 = automatic
   * (default 1). Results do not depend on it. */
  void setNumberOfThreads(unsigned int threads)
  {
    threads_ = threads;
    network_.setNumberOfThreads(static_cast<int>(threads));
  }

  /** \brief Whether the network's outputs w are passed through the rejection
   * transform w' = sigmoid((w - mean w) / std w) over the cloud's valid points
   * (default true). This is the transform the weights are trained through
   * (train/trainer.h): the shipped model's outputs are meant to be used that way.
   * The order of the points by weight is the same either way, so a rejection ratio
   * drops the same points. false gives the raw network outputs. */
  void setWeightNormalization(bool normalize)
  {
    normalize_weights_ = normalize;
  }

  /** \brief The weight-normalisation setting. */
  bool getWeightNormalization() const
  {
    return normalize_weights_;
  }

  /** \brief The GICP-regularised covariances of the last compute(), one per input
   * point (indexed like the input cloud; identity for invalid points), to pass to
   * the registration's setSourceCovariances / setTargetCovariances. A new vector
   * per compute(): pointers handed out earlier stay valid and unchanged. Null for a
   * cell model, which computes none (the registration computes those it needs). */
  MatricesVectorPtr getCovariances() const
  {
    return covariances_;
  }

  /** \brief The kd-tree over the input cloud's finite points that the last
   * compute() built (null before, and for a cell model), to pass to the registration's
   * setSourceSearchTree / setTargetSearchTree with getCovariances() so the cloud
   * is not indexed twice. A new tree per compute(). */
  SearchTreeConstPtr getSearchTree() const
  {
    return tree_;
  }

  /** \brief The raw network inputs of the last compute(), one column per point of
   * getFeatureIndices() (features in the model's order, before standardisation). */
  const Eigen::MatrixXf& getFeatures() const
  {
    return features_;
  }

  /** \brief Input-cloud index of each column of getFeatures(). */
  const std::vector<int>& getFeatureIndices() const
  {
    return feature_indices_;
  }

protected:
  using pcl::Feature<PointInT, PointOutT>::feature_name_;
  using pcl::Feature<PointInT, PointOutT>::input_;
  using pcl::Feature<PointInT, PointOutT>::indices_;
  using pcl::Feature<PointInT, PointOutT>::surface_;
  using pcl::Feature<PointInT, PointOutT>::k_;
  using pcl::Feature<PointInT, PointOutT>::search_radius_;
  using pcl::Feature<PointInT, PointOutT>::fake_surface_;

  /** \brief Checks the input, k and the model (loading the default model if none is
   * set); builds no pcl search tree. */
  bool initCompute() override;

  /** \brief Covariances, features and the network's weights. */
  void computeFeature(PointCloudOut& output) override;

private:
  /** \brief Whether the model's feature list is what this point type provides. */
  bool modelMatchesPointType(std::string& error) const;
  /** The kd-tree and k-neighbour covariances (and their eigen-decompositions) of
   * points_, for a nearest-neighbour model; false (and PCL_ERROR) with fewer than k. */
  bool computeNearestNeighbourhoods(int threads);

  core::Model model_;
  core::WeightNetwork<float> network_;
  bool has_model_ = false;
  bool normalize_weights_ = true;
  bool with_intensity_ = false;
  core::FeatureNeighbourhood neighbourhood_ = core::FeatureNeighbourhood::nearest;
  double epsilon_ = 1e-3;
  unsigned int threads_ = 1;

  MatricesVectorPtr covariances_;
  SearchTreeConstPtr tree_;
  Eigen::MatrixXf features_;
  std::vector<int> feature_indices_;
  core::KdTree::Points points_;
  std::vector<core::NeighbourhoodEigen> eigen_;
  std::vector<double> plane_offsets_; ///< a cell model's feature 6
  Eigen::VectorXf weights_;
};

} // namespace pcl_wgicp

#if defined(PCL_NO_PRECOMPILE) || defined(PCL_WGICP_COMPILING_INSTANTIATIONS)
// Template bodies for any point type (and for the library's instantiation unit).
#include <pcl_wgicp/impl/point_weight_estimation.hpp>
#else
// Compiled once in the library for the common point types; for another point
// type include <pcl_wgicp/impl/point_weight_estimation.hpp> (or define
// PCL_NO_PRECOMPILE), as for PCL's own features.
extern template class pcl_wgicp::PointWeightEstimation<pcl::PointXYZ>;
extern template class pcl_wgicp::PointWeightEstimation<pcl::PointXYZI>;
extern template class pcl_wgicp::PointWeightEstimation<pcl::PointXYZ,
                                                       pcl_wgicp::PointXYZW>;
extern template class pcl_wgicp::PointWeightEstimation<pcl::PointXYZI,
                                                       pcl_wgicp::PointXYZIW>;
#endif
