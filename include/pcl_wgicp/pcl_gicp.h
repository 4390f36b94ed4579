/**
 * pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>, the baseline the
 * library compares with (odometry's RegistrationMethod::PCL_GICP, the tests' parity
 * checks), pre-compiled in the library with the PCL classes it is built of
 * (src/wgicp_pcl_types.cpp). Include this header instead of <pcl/registration/gicp.h>
 * and none of them is compiled again in your translation unit (about 6 s of a GCC -O3
 * compile of one test file). Other point types, and any translation unit with
 * PCL_NO_PRECOMPILE defined, compile PCL's templates as usual.
 */
#pragma once

#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>

// PCL_WGICP_INSTANTIATE_PCL_GICP(MACRO): the pre-compiled classes, Scalar float.
#define PCL_WGICP_INSTANTIATE_PCL_GICP(MACRO)                                          \
  MACRO(pcl::Registration<pcl::PointXYZ, pcl::PointXYZ>)                               \
  MACRO(pcl::registration::CorrespondenceEstimationBase<pcl::PointXYZ, pcl::PointXYZ>) \
  MACRO(pcl::registration::CorrespondenceEstimation<pcl::PointXYZ, pcl::PointXYZ>)     \
  MACRO(pcl::registration::TransformationEstimationSVD<pcl::PointXYZ, pcl::PointXYZ>)  \
  MACRO(pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>)                      \
  MACRO(pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>)

#if !defined(PCL_NO_PRECOMPILE) && !defined(PCL_WGICP_COMPILING_INSTANTIATIONS)
#define PCL_WGICP_EXTERN_CLASS(...) extern template class __VA_ARGS__;
PCL_WGICP_INSTANTIATE_PCL_GICP(PCL_WGICP_EXTERN_CLASS)
#undef PCL_WGICP_EXTERN_CLASS
#endif
