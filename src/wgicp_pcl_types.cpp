// Pre-compiled WeightedGeneralizedIterativeClosestPoint for PCL's point types
// pcl::PointXYZ and pcl::PointXYZI, Scalar float and double (wgicp.h).
#define PCL_WGICP_COMPILING_INSTANTIATIONS
// PCL compiles its searches for its own point types: their template bodies are not
// needed.
#define PCL_WGICP_PCL_PRECOMPILED_TYPE
#include <pcl_wgicp/wgicp.h>

template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ, float>;
template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ, double>;
template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZI, pcl::PointXYZI, float>;
template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZI, pcl::PointXYZI, double>;
