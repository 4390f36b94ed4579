// Pre-compiled WeightedGeneralizedIterativeClosestPoint for pcl_wgicp::PointXYZIW.
#define PCL_WGICP_COMPILING_INSTANTIATIONS
#include <pcl_wgicp/wgicp.h>

template class pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl_wgicp::PointXYZIW, pcl_wgicp::PointXYZIW, float>;
template class pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl_wgicp::PointXYZIW, pcl_wgicp::PointXYZIW, double>;
