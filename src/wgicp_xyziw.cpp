// Pre-compiled WeightedGeneralizedIterativeClosestPoint for pcl_wgicp::PointXYZIW.
#define PCL_WGICP_COMPILING_INSTANTIATIONS
#include <pcl_wgicp/wgicp.h>

template class pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<
    pcl_wgicp::PointXYZIW,
    pcl_wgicp::PointXYZIW,
    float>;
template class pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<
    pcl_wgicp::PointXYZIW,
    pcl_wgicp::PointXYZIW,
    double>;

// PCL compiles its base classes and searches only for its own point types; these
// are ours, so the library provides them (a user TU includes no PCL impl header).
template class pcl::PCLBase<pcl_wgicp::PointXYZIW>;
template class pcl::search::KdTree<pcl_wgicp::PointXYZIW>;
template class pcl::KdTreeFLANN<pcl_wgicp::PointXYZIW>;
