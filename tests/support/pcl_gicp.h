// pcl::GeneralizedIterativeClosestPoint<PointXYZ, PointXYZ>, the reference the
// tests compare with, compiled once (tests/support/pcl_gicp.cpp) instead of in
// every test that uses it.
#pragma once

#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>

extern template class pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ,
                                                            pcl::PointXYZ>;
