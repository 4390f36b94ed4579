// The check of the odometry's options (check_options.h).
#include "check_options.h"

#include <cmath>

namespace pcl_wgicp
{
namespace odometry
{

void
checkOptions(const OdometryOptions& o)
{
  if (!(o.voxel_size >= 0.0) || o.covariance_neighbours < 3
      || o.soft_correspondences < 1 || !(o.soft_scale > 0.0)
      || !(o.max_correspondence_distance > 0.0)
      || !(o.rejection_ratio >= 0.0 && o.rejection_ratio < 1.0)
      || !(o.rejection_threshold >= 0.0 && o.rejection_threshold < 1.0)
      || !(o.motion_prior >= 0.0 && std::isfinite(o.motion_prior)) || o.threads < 0
      || o.local_map_keyframes < 0 || !(o.keyframe_distance >= 0.0)
      || !(o.keyframe_angle_deg >= 0.0) || !(o.frame_period > 0.0)
      || o.deskew_passes < 1 || o.deskew_passes > 2 || !(o.sweep.period > 0.0))
    throw OdometryError(
        "OdometryOptions: voxel_size >= 0, covariance_neighbours >= 3, "
        "soft_correspondences >= 1, soft_scale > 0, "
        "max_correspondence_distance > 0, rejection_ratio and rejection_threshold "
        "in [0, 1), a finite motion_prior >= 0, "
        "threads >= 0, local_map_keyframes >= 0, keyframe_distance >= 0, "
        "keyframe_angle_deg >= 0, sweep and frame periods > 0 and deskew_passes 1 or 2 "
        "are required");
  if (o.method == RegistrationMethod::PCL_GICP && o.motion_prior > 0.0)
    throw OdometryError(
        "OdometryOptions: pcl::GeneralizedIterativeClosestPoint has no motion prior");
  if (o.method == RegistrationMethod::PCL_GICP && !o.model.empty())
    throw OdometryError(
        "OdometryOptions: pcl::GeneralizedIterativeClosestPoint takes no "
        "weights (model)");
}

} // namespace odometry
} // namespace pcl_wgicp
