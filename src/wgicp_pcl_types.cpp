// Pre-compiled WeightedGeneralizedIterativeClosestPoint (Scalar float and double,
// wgicp.h) and PointWeightEstimation (point_weight_estimation.h) for PCL's point types
// pcl::PointXYZ and pcl::PointXYZI: one translation unit, so the headers are parsed
// once.
#define PCL_WGICP_COMPILING_INSTANTIATIONS
// PCL compiles its searches for its own point types: their template bodies are not
// needed.
#define PCL_WGICP_PCL_PRECOMPILED_TYPE
#include <pcl_wgicp/pcl_gicp.h>
#include <pcl_wgicp/point_weight_estimation.h>
#include <pcl_wgicp/wgicp.h>

template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ, float>;
template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ, double>;
template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZI, pcl::PointXYZI, float>;
template class pcl_wgicp::
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZI, pcl::PointXYZI, double>;

template class pcl_wgicp::PointWeightEstimation<pcl::PointXYZ>;
template class pcl_wgicp::PointWeightEstimation<pcl::PointXYZI>;
template class pcl_wgicp::PointWeightEstimation<pcl::PointXYZ, pcl_wgicp::PointXYZW>;
template class pcl_wgicp::PointWeightEstimation<pcl::PointXYZI, pcl_wgicp::PointXYZIW>;

// PCL's GICP for pcl::PointXYZ and the classes it is built of, the baseline the library
// compares with (pcl_gicp.h).
#define PCL_WGICP_INSTANTIATE_CLASS(...) template class __VA_ARGS__;
PCL_WGICP_INSTANTIATE_PCL_GICP(PCL_WGICP_INSTANTIATE_CLASS)
