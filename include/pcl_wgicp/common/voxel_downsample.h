/**
 * Voxel-grid downsampling, the way every program and the training data do it: one
 * centroid per occupied cube of side `leaf` metres (pcl::VoxelGrid), non-finite points
 * dropped.
 */
#pragma once

#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>

namespace pcl_wgicp
{
namespace common
{

/** \brief Voxel-grid centroids of a cloud.
 * \param[in] cloud input cloud
 * \param[in] leaf voxel side in metres; 0 (or negative) returns a copy of the cloud
 * \return the downsampled cloud (a new cloud; the input is not changed) */
template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr
voxelDownsample(const typename pcl::PointCloud<PointT>::ConstPtr& cloud, double leaf)
{
  typename pcl::PointCloud<PointT>::Ptr out(new pcl::PointCloud<PointT>);
  if (!(leaf > 0.0)) {
    *out = *cloud;
    return out;
  }
  pcl::VoxelGrid<PointT> grid;
  const float l = static_cast<float>(leaf);
  grid.setLeafSize(l, l, l);
  grid.setInputCloud(cloud);
  grid.filter(*out);
  return out;
}

} // namespace common
} // namespace pcl_wgicp
