// core::estimateWithFixedCorrespondences and core::eulerRotationGradient: the
// pcl::GeneralizedIterativeClosestPoint entry points, on the core's arrays.
#include <pcl_wgicp/core/weighted_gicp.h>

#include <pcl_wgicp/core/se3.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <limits>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

void
estimateWithFixedCorrespondences(const KdTree::Points& src,
                                 const Matrix3dVector& source_covariances,
                                 const std::vector<int>& indices_src,
                                 const KdTree::Points& tgt,
                                 const Matrix3dVector& target_covariances,
                                 const std::vector<int>& indices_tgt,
                                 int max_iterations,
                                 Eigen::Matrix4d& T)
{
  std::vector<int> active;
  std::vector<int> target_of(src.size(), -1);
  for (std::size_t k = 0; k < indices_src.size() && k < indices_tgt.size(); ++k) {
    const int i = indices_src[k], j = indices_tgt[k];
    if (i < 0 || j < 0 || static_cast<std::size_t>(i) >= src.size()
        || static_cast<std::size_t>(j) >= tgt.size() || !src[i].allFinite()
        || !tgt[j].allFinite())
      continue;
    if (target_of[i] < 0)
      active.push_back(i);
    target_of[i] = j;
  }
  const std::vector<double> wa(src.size(), 1.0), wb(tgt.size(), 1.0);
  FactorInput in;
  in.source_points = &src;
  in.source_covariances = &source_covariances;
  in.source_weights = &wa;
  in.active_source = &active;
  in.target_points = &tgt;
  in.target_covariances = &target_covariances;
  in.target_weights = &wb;
  // Fixed correspondences: the "search" returns the given partner of each source.
  const NeighbourSearch fixed
      = [&target_of](
            int source, const Eigen::Vector3f&, int, float, int* idx, float* sq) {
          idx[0] = target_of[source];
          sq[0] = 0.0f;
          return 1;
        };
  FactorSettings settings;
  settings.max_sq_distance = std::numeric_limits<double>::infinity();
  settings.threads = 1;
  WgicpFactor factor(in, fixed, settings);
  LmSettings lm;
  lm.max_iterations = std::max(1, max_iterations);
  lm.rotation_epsilon = 1e-10;
  lm.translation_epsilon = 1e-10;
  const LmResult result = solveLevenbergMarquardt(factor, T, lm);
  if (result.transformation.allFinite() && result.status != LmStatus::numerical_failure)
    T = result.transformation;
}

void
eulerRotationGradient(const Vector6d& x, const Eigen::Matrix3d& dCost_dR_T, Vector6d& g)
{
  // R = Rz(x[5]) Ry(x[4]) Rx(x[3]), as pcl::GICP's applyState.
  const Eigen::Matrix3d Rx
      = Eigen::AngleAxisd(x[3], Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d Ry
      = Eigen::AngleAxisd(x[4], Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d Rz
      = Eigen::AngleAxisd(x[5], Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d dR_droll = Rz * Ry * Rx * skew(Eigen::Vector3d::UnitX());
  const Eigen::Matrix3d dR_dpitch = Rz * Ry * skew(Eigen::Vector3d::UnitY()) * Rx;
  const Eigen::Matrix3d dR_dyaw = skew(Eigen::Vector3d::UnitZ()) * Rz * Ry * Rx;
  // dCost = trace(dCost/dR^T * dR)
  g[3] = (dCost_dR_T * dR_droll).trace();
  g[4] = (dCost_dR_T * dR_dpitch).trace();
  g[5] = (dCost_dR_T * dR_dyaw).trace();
}

} // namespace core
} // namespace pcl_wgicp
