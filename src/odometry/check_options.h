// Private to the odometry's sources: the check of its options.
#pragma once

#include <pcl_wgicp/odometry/odometry.h>

namespace pcl_wgicp
{
namespace odometry
{

/** \throws OdometryError for options out of range, or a pcl::GICP odometry asked for a
 * motion prior or weights */
void checkOptions(const OdometryOptions& o);

} // namespace odometry
} // namespace pcl_wgicp
