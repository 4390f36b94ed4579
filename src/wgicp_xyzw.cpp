// Pre-compiled WeightedGeneralizedIterativeClosestPoint for pcl_wgicp::PointXYZW.
#define PCL_WGICP_COMPILING_INSTANTIATIONS
#include <pcl_wgicp/wgicp.h>

template class pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl_wgicp::PointXYZW,
                                                                   pcl_wgicp::PointXYZW,
                                                                   float>;
template class pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl_wgicp::PointXYZW,
                                                                   pcl_wgicp::PointXYZW,
                                                                   double>;

// PCL compiles its base classes and searches only for its own point types; these
// are ours, so the library provides them (a user TU includes no PCL impl header).
template class pcl::PCLBase<pcl_wgicp::PointXYZW>;
template class pcl::search::KdTree<pcl_wgicp::PointXYZW>;
template class pcl::KdTreeFLANN<pcl_wgicp::PointXYZW>;
