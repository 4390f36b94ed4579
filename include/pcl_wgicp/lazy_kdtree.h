/**
 * pcl::search::KdTree that builds its FLANN index on the first query instead
 * of in setInputCloud.
 *
 * WeightedGeneralizedIterativeClosestPoint uses it as its default target and
 * source search method: its own registration runs on faster kd-trees
 * (core/kdtree.h), so the FLANN index is only built if something else, such
 * as pcl::Registration::getFitnessScore called through a base-class pointer,
 * actually queries it. A tree the user installs with setSearchMethodTarget or
 * setSearchMethodSource is any other pcl::search::KdTree, and is used as is.
 */
#pragma once

#include <pcl/search/kdtree.h>

#include <mutex>

namespace pcl_wgicp
{

template <typename PointT> class LazyKdTree : public pcl::search::KdTree<PointT>
{
public:
  using Base = pcl::search::KdTree<PointT>;
  using PointCloudConstPtr = typename Base::PointCloudConstPtr;
  using IndicesConstPtr = pcl::IndicesConstPtr;
  using Ptr = pcl::shared_ptr<LazyKdTree<PointT>>;
  using Base::nearestKSearch;
  using Base::radiusSearch;

  LazyKdTree() : Base(true) {}

  /** \brief Remember the cloud; the index is built on the first query. */
  void setInputCloud(const PointCloudConstPtr& cloud,
                     const IndicesConstPtr& indices = IndicesConstPtr()) override
  {
    std::lock_guard<std::mutex> lock(mutex_);
    this->input_ = cloud;
    this->indices_ = indices;
    built_ = false;
  }

  int nearestKSearch(const PointT& point,
                     int k,
                     pcl::Indices& k_indices,
                     std::vector<float>& k_sqr_distances) const override
  {
    ensureBuilt();
    return Base::nearestKSearch(point, k, k_indices, k_sqr_distances);
  }

  int radiusSearch(const PointT& point,
                   double radius,
                   pcl::Indices& k_indices,
                   std::vector<float>& k_sqr_distances,
                   unsigned int max_nn = 0) const override
  {
    ensureBuilt();
    return Base::radiusSearch(point, radius, k_indices, k_sqr_distances, max_nn);
  }

  /** \brief Whether the FLANN index has been built (for tests). */
  bool isBuilt() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    return built_;
  }

private:
  void ensureBuilt() const
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (built_ || !this->input_)
      return;
    auto* self = const_cast<LazyKdTree*>(this);
    self->Base::setInputCloud(this->input_, this->indices_);
    built_ = true;
  }

  mutable std::mutex mutex_;
  mutable bool built_ = false;
};

} // namespace pcl_wgicp
