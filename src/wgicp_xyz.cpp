// Pre-compiled WeightedGeneralizedIterativeClosestPoint for pcl::PointXYZ.
#define PCL_WGICP_COMPILING_INSTANTIATIONS
#include <pcl_wgicp/wgicp.h>

template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ, float>;
template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ, double>;
