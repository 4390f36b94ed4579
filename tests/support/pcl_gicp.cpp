// The one instantiation of pcl::GeneralizedIterativeClosestPoint the tests share.
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>

template class pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>;
