// Pre-compiled WeightedGeneralizedIterativeClosestPoint for pcl::PointXYZI.
#define PCL_WGICP_COMPILING_INSTANTIATIONS
// PCL compiles its searches for its own point types: their template bodies are not
// needed.
#define PCL_WGICP_PCL_PRECOMPILED_TYPE
#include <pcl_wgicp/wgicp.h>

template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZI, pcl::PointXYZI, float>;
template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZI, pcl::PointXYZI, double>;
