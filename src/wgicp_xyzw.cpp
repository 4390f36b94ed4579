// Pre-compiled WeightedGeneralizedIterativeClosestPoint for pcl_wgicp::PointXYZW.
#define PCL_WGICP_COMPILING_INSTANTIATIONS
#include <pcl_wgicp/wgicp.h>

template class pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl_wgicp::PointXYZW, pcl_wgicp::PointXYZW, float>;
template class pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl_wgicp::PointXYZW, pcl_wgicp::PointXYZW, double>;
