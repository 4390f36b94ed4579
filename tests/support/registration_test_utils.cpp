// The PCD loading and voxel filtering of registration_test_utils.h, compiled once
// for the point type the tests use.
#include "registration_test_utils.h"

#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>

namespace pcl_wgicp_test
{

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr
loadPcd(const std::string& path)
{
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  if (pcl::io::loadPCDFile(path, *cloud) != 0)
    cloud->clear();
  return cloud;
}

template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr
voxelize(const typename pcl::PointCloud<PointT>::ConstPtr& cloud, float leaf)
{
  typename pcl::PointCloud<PointT>::Ptr out(new pcl::PointCloud<PointT>);
  pcl::VoxelGrid<PointT> grid;
  grid.setLeafSize(leaf, leaf, leaf);
  grid.setInputCloud(cloud);
  grid.filter(*out);
  return out;
}

template pcl::PointCloud<pcl::PointXYZ>::Ptr
loadPcd<pcl::PointXYZ>(const std::string& path);
template pcl::PointCloud<pcl::PointXYZ>::Ptr
voxelize<pcl::PointXYZ>(const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cloud,
                        float leaf);

} // namespace pcl_wgicp_test
