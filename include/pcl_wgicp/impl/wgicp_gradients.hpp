/**
 * Gradients of the estimated pose (DESIGN §3-4). PLACEHOLDER: being written.
 */
#pragma once

#include <pcl_wgicp/wgicp.h>

namespace pcl_wgicp {

template <typename PointSource, typename PointTarget, typename Scalar>
bool
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::computeGradients()
{
  PCL_ERROR("[pcl_wgicp::%s::computeGradients] not available yet\n", getClassName().c_str());
  return false;
}

template <typename PointSource, typename PointTarget, typename Scalar>
typename WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::WeightGradients
WeightedGeneralizedIterativeClosestPoint<PointSource, PointTarget, Scalar>::backpropagate(
    const Eigen::Matrix4d&)
{
  return WeightGradients();
}

} // namespace pcl_wgicp
