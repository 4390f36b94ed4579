#ifndef PCL_WGICP_IMPL_POINT_WEIGHT_ESTIMATION_HPP_
#define PCL_WGICP_IMPL_POINT_WEIGHT_ESTIMATION_HPP_

#include <pcl_wgicp/common/spare_buffers.h>
#include <pcl_wgicp/common/threads.h>
#include <pcl_wgicp/core/cell_neighbourhoods.h>
#include <pcl_wgicp/core/estimator_buffers.h>
#include <pcl_wgicp/core/model_cache.h>
#include <pcl_wgicp/core/point_features.h>
#include <pcl_wgicp/core/training_losses.h>
#include <pcl_wgicp/model_path.h>
#include <pcl_wgicp/point_weight_estimation.h>

#include <pcl/common/copy_point.h>
#include <pcl/console/print.h>
#include <pcl/type_traits.h>

#include <cmath>
#include <limits>
#include <type_traits>

namespace pcl_wgicp
{

namespace weight_estimation_detail
{

/** The point's intensity when its type has one (else 0, never asked for). */
template <typename PointT>
inline double
intensityOf(const PointT& p)
{
  if constexpr (pcl::traits::has_field<PointT, pcl::fields::intensity>::value)
    return static_cast<double>(p.intensity);
  else {
    (void)p;
    return 0.0;
  }
}

inline std::string
joinNames(const std::vector<std::string>& names)
{
  std::string s = "[";
  for (std::size_t i = 0; i < names.size(); ++i)
    s += (i ? ", " : "") + names[i];
  return s + "]";
}

} // namespace weight_estimation_detail

template <typename PointInT, typename PointOutT>
PointWeightEstimation<PointInT, PointOutT>::PointWeightEstimation()
{
  feature_name_ = "PointWeightEstimation";
  k_ = 20;
}

template <typename PointInT, typename PointOutT>
PointWeightEstimation<PointInT, PointOutT>::~PointWeightEstimation()
{
  // Never computed (or moved from): leave the spare there is.
  if (points_.capacity() == 0)
    return;
  core::EstimatorBuffers spare;
  spare.points = std::move(points_);
  spare.eigen = std::move(eigen_);
  spare.network = std::move(network_);
  core::SpareEstimatorBuffers::keep(std::move(spare));
}

template <typename PointInT, typename PointOutT>
void
PointWeightEstimation<PointInT, PointOutT>::setModel(const core::Model& model)
{
  core::validateModel(model, "<model>");
  bool with_intensity = false;
  core::FeatureNeighbourhood neighbourhood = core::FeatureNeighbourhood::nearest;
  if (!core::parseFeatureNames(model.feature_names, neighbourhood, with_intensity))
    throw core::ModelError(
        "<model>",
        "its input features " + weight_estimation_detail::joinNames(model.feature_names)
            + " are not what PointWeightEstimation computes: "
            + weight_estimation_detail::joinNames(core::pointFeatureNames(false))
            + " or "
            + weight_estimation_detail::joinNames(
                core::pointFeatureNames(false, core::FeatureNeighbourhood::cells))
            + ", optionally followed by intensity");
  network_ = core::makeNetwork<float>(model);
  network_.setNumberOfThreads(static_cast<int>(threads_));
  model_ = model;
  with_intensity_ = with_intensity;
  neighbourhood_ = neighbourhood;
  has_model_ = true;
}

template <typename PointInT, typename PointOutT>
void
PointWeightEstimation<PointInT, PointOutT>::setModel(const std::string& path)
{
  setModel(*core::loadModelCached(resolveModelPath(path))); // read once per process
}

template <typename PointInT, typename PointOutT>
bool
PointWeightEstimation<PointInT, PointOutT>::modelMatchesPointType(
    std::string& error) const
{
  if (with_intensity_
      && !pcl::traits::has_field<PointInT, pcl::fields::intensity>::value) {
    error = "the model needs intensity but the input point type has none";
    return false;
  }
  return true;
}

template <typename PointInT, typename PointOutT>
bool
PointWeightEstimation<PointInT, PointOutT>::initCompute()
{
  const char* name = this->getClassName().c_str();
  if (!pcl::PCLBase<PointInT>::initCompute()) {
    PCL_ERROR("[pcl_wgicp::%s::compute] no input cloud.\n", name);
    return false;
  }
  if (input_->empty()) {
    PCL_ERROR("[pcl_wgicp::%s::compute] the input cloud is empty.\n", name);
    return false;
  }
  if (surface_ && surface_ != input_) {
    PCL_ERROR("[pcl_wgicp::%s::compute] setSearchSurface is not supported: the "
              "covariances come from the input cloud itself, as in the registration.\n",
              name);
    return false;
  }
  if (search_radius_ != 0.0) {
    PCL_ERROR("[pcl_wgicp::%s::compute] radius search is not supported; use "
              "setKSearch (and setRadiusSearch(0)).\n",
              name);
    return false;
  }
  if (k_ < 3) {
    PCL_ERROR("[pcl_wgicp::%s::compute] k is %d; a covariance needs at least 3 "
              "neighbours (default 20).\n",
              name,
              k_);
    return false;
  }
  if (!has_model_) {
    try {
      setModel(std::string());
    } catch (const core::ModelError& e) {
      PCL_ERROR("[pcl_wgicp::%s::compute] no model set (setModel) and the default "
                "model cannot be used: %s\n",
                name,
                e.what());
      return false;
    }
  }
  std::string error;
  if (!modelMatchesPointType(error)) {
    PCL_ERROR("[pcl_wgicp::%s::compute] %s.\n", name, error.c_str());
    return false;
  }
  for (const auto index : *indices_)
    if (index < 0 || static_cast<std::size_t>(index) >= input_->size()) {
      PCL_ERROR(
          "[pcl_wgicp::%s::compute] index %d is outside the cloud of %zu points.\n",
          name,
          static_cast<int>(index),
          input_->size());
      return false;
    }
  return true;
}

template <typename PointInT, typename PointOutT>
bool
PointWeightEstimation<PointInT, PointOutT>::computeNearestNeighbourhoods(int threads)
{
  auto tree = std::make_shared<core::KdTree>();
  tree->build(points_);
  auto covariances = common::SpareBuffers<MatricesVector>::makeShared(points_.size());
  if (!core::computeCovariances(
          *tree, points_, k_, epsilon_, threads, *covariances, &eigen_)) {
    PCL_ERROR("[pcl_wgicp::%s::compute] the cloud has %zu finite points, fewer than "
              "k = %d.\n",
              this->getClassName().c_str(),
              tree->size(),
              k_);
    covariances_.reset();
    tree_.reset();
    return false;
  }
  covariances_ = covariances;
  tree_ = tree;
  return true;
}

template <typename PointInT, typename PointOutT>
void
PointWeightEstimation<PointInT, PointOutT>::computeFeature(PointCloudOut& output)
{
  const std::size_t n = input_->size();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const int threads = common::resolveThreadCount(static_cast<int>(threads_));
  if (points_.capacity() == 0) { // a new estimator: take a destroyed one's buffers
    core::EstimatorBuffers spare = core::SpareEstimatorBuffers::take(0);
    points_ = std::move(spare.points);
    eigen_ = std::move(spare.eigen);
    network_.adoptBuffers(spare.network);
  }

  // Float points (NaN when invalid). A nearest-neighbour model uses the
  // registration's kd-tree and covariance routine, so the covariances it hands over
  // are identical; a cell model needs neither.
  points_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const PointInT& p = (*input_)[i];
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
      points_[i] = Eigen::Vector3f(p.x, p.y, p.z);
    else
      points_[i] = Eigen::Vector3f::Constant(nan);
  }
  if (neighbourhood_ == core::FeatureNeighbourhood::cells) {
    // First stage only: no k-NN search; the registration computes the k-neighbour
    // covariances of the points the weights keep.
    core::computeCellNeighbourhoods(
        points_, core::kFeatureCellSize, threads, eigen_, &plane_offsets_);
    covariances_.reset();
    tree_.reset();
  } else if (!computeNearestNeighbourhoods(threads)) {
    output.width = output.height = 0;
    output.clear();
    return;
  }

  // Network inputs for the valid indexed points.
  const int dim = network_.getArchitecture().input_dim;
  feature_indices_.clear();
  feature_indices_.reserve(indices_->size());
  for (const auto index : *indices_)
    if (points_[index].allFinite())
      feature_indices_.push_back(static_cast<int>(index));
  features_.resize(dim, static_cast<Eigen::Index>(feature_indices_.size()));
  for (std::size_t c = 0; c < feature_indices_.size(); ++c) {
    const int i = feature_indices_[c];
    float* out = features_.col(static_cast<Eigen::Index>(c)).data();
    const Eigen::Vector3d p = points_[i].cast<double>();
    core::computePointFeatures(p, eigen_[i].eigenvalues, eigen_[i].normal, out);
    if (neighbourhood_ == core::FeatureNeighbourhood::cells)
      out[core::kCellPlaneOffsetFeature] = static_cast<float>(plane_offsets_[i]);
    if (with_intensity_)
      out[core::kNumGeometricFeatures]
          = static_cast<float>(weight_estimation_detail::intensityOf((*input_)[i]));
  }
  if (!features_.allFinite()) { // e.g. an infinite intensity
    PCL_ERROR(
        "[pcl_wgicp::%s::compute] a point has a non-finite feature (intensity?).\n",
        this->getClassName().c_str());
    output.width = output.height = 0;
    output.clear();
    return;
  }
  network_.setNumberOfThreads(threads);
  network_.forward(features_, weights_);
  if (normalize_weights_ && weights_.size() > 0)
    weights_ = core::sigmoidRejection(weights_.cast<double>()).weights.cast<float>();

  output.is_dense = true;
  std::size_t next = 0;
  for (std::size_t k = 0; k < indices_->size(); ++k) {
    const int i = static_cast<int>((*indices_)[k]);
    pcl::copyPoint((*input_)[i], output[k]);
    if (points_[i].allFinite()) {
      output[k].weight = weights_(static_cast<Eigen::Index>(next++));
    } else {
      output[k].weight = nan;
      output.is_dense = false;
    }
  }
}

} // namespace pcl_wgicp

#endif // PCL_WGICP_IMPL_POINT_WEIGHT_ESTIMATION_HPP_
