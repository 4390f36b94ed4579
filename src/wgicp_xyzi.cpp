// Pre-compiled WeightedGeneralizedIterativeClosestPoint for pcl::PointXYZI.
#define PCL_WGICP_COMPILING_INSTANTIATIONS
#include <pcl_wgicp/wgicp.h>

template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZI, pcl::PointXYZI, float>;
template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZI, pcl::PointXYZI, double>;
