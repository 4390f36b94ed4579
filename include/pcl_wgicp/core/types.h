/**
 * The core's matrix types, in a header light enough for every other header.
 */
#pragma once

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <vector>

namespace pcl_wgicp
{
namespace core
{

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Matrix3dVector
    = std::vector<Eigen::Matrix3d, Eigen::aligned_allocator<Eigen::Matrix3d>>;

} // namespace core
} // namespace pcl_wgicp
