// Pre-compiled WeightedGeneralizedIterativeClosestPoint for the library's point types
// pcl_wgicp::PointXYZW and pcl_wgicp::PointXYZIW (point_types.h), Scalar float and
// double (wgicp.h).
#define PCL_WGICP_COMPILING_INSTANTIATIONS
#include <pcl_wgicp/wgicp.h>

#define PCL_WGICP_INSTANTIATE_OWN_TYPE(T)                                              \
  template class pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<T, T, float>;     \
  template class pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<T, T, double>;    \
  /* PCL compiles its base classes and searches only for its own point types: the */   \
  /* library provides them for its own (a user's translation unit includes no PCL */   \
  /* impl header). */                                                                  \
  template class pcl::PCLBase<T>;                                                      \
  template class pcl::search::KdTree<T>;                                               \
  template class pcl::KdTreeFLANN<T>;

PCL_WGICP_INSTANTIATE_OWN_TYPE(pcl_wgicp::PointXYZW)
PCL_WGICP_INSTANTIATE_OWN_TYPE(pcl_wgicp::PointXYZIW)
