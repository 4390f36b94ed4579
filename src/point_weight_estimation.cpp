// Explicit instantiations of PointWeightEstimation for the common point types.
#define PCL_WGICP_COMPILING_INSTANTIATIONS
#include <pcl_wgicp/point_weight_estimation.h>

template class pcl_wgicp::PointWeightEstimation<pcl::PointXYZ>;
template class pcl_wgicp::PointWeightEstimation<pcl::PointXYZI>;
template class pcl_wgicp::PointWeightEstimation<pcl::PointXYZ, pcl_wgicp::PointXYZW>;
template class pcl_wgicp::PointWeightEstimation<pcl::PointXYZI, pcl_wgicp::PointXYZIW>;
