/*
 * pcl_wgicp — ray casting a street scene with the simulated lidar.
 *
 * A per-frame broad phase keeps only the primitives within range, moves them into the
 * sensor frame and buckets them by azimuth (0.5° bins); each ray then tests its bin.
 * Rays are intersected analytically with the ground plane, boxes, cylinders and tree
 * canopies; noise and dropout come from counter-based hashes of (seed, frame, beam,
 * column), so a scan does not depend on the number of threads.
 */
#pragma once

#include <pcl_wgicp/sim/lidar_model.h>
#include <pcl_wgicp/sim/street_scene.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace pcl_wgicp
{
namespace sim
{

/** \brief One simulated scan in the sensor frame and its per-point labels. */
struct SimulatedFrame {
  pcl::PointCloud<pcl::PointXYZI>::Ptr
      cloud;                        ///< x forward, y left, z up; intensity in [0, 1]
  std::vector<std::uint8_t> labels; ///< per point: 0 static, 1 dynamic (moving object)
};

/** \brief Casts the lidar's rays into a scene (which must outlive it). */
class RayCaster
{
public:
  /** \param[in] scene the street
   * \param[in] lidar beam pattern, ranges and noise
   */
  RayCaster(const StreetScene& scene, const LidarModel& lidar);

  /** \brief One scan with noise and dropout, ordered by beam (top first), then by
   * azimuth (Velodyne order: from behind the car, clockwise seen from above).
   * \param[in] pose sensor pose in the world
   * \param[in] time scene time of the scan (moving objects), seconds
   * \param[in] seed noise seed
   * \param[in] frame frame index (noise key, header.seq)
   */
  SimulatedFrame scan(const Eigen::Matrix4d& pose,
                      double time,
                      std::uint64_t seed,
                      std::size_t frame) const;

  /** \brief Noise-free reference: the range along a world ray at a time, testing every
   * primitive (no broad phase). Tree canopies are skipped (their returns are random).
   * \param[out] dynamic whether the hit object moves, if not null
   * \return range in metres, or +inf when nothing is hit */
  double castRay(const Eigen::Vector3d& origin,
                 const Eigen::Vector3d& direction,
                 double time,
                 bool* dynamic) const;

private:
  const StreetScene& scene_;
  LidarModel lidar_;
  std::vector<double> elevations_;
};

} // namespace sim
} // namespace pcl_wgicp
