// Pre-compiled WeightedGeneralizedIterativeClosestPoint for pcl::PointNormal.
#define PCL_WGICP_COMPILING_INSTANTIATIONS
#include <pcl_wgicp/wgicp.h>

template class pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl::PointNormal, pcl::PointNormal, float>;
template class pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl::PointNormal, pcl::PointNormal, double>;
