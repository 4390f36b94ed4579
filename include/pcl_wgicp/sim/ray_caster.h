/*
 * pcl_wgicp — ray casting a street scene with the simulated lidar.
 *
 * A per-frame broad phase keeps only the primitives within range, moves them into the
 * sensor frame and buckets them by azimuth (0.5° bins); each ray then tests its bin.
 * Rays are intersected analytically with the ground plane, boxes, cylinders and tree
 * canopies; noise and dropout come from counter-based hashes of (seed, frame, beam,
 * column), so a scan does not depend on the number of threads.
 *
 * A sweep (SensorSweep::period > 0) takes column c at time tau = core::sweepTime of its
 * azimuth (core/deskew.h's default SweepModel), from the sensor pose at that time and
 * against the moving objects where they are then; each point is written in the sensor
 * frame of its own time, as a spinning lidar does.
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
  /** \brief Per point: when it was taken relative to the scan's reference time,
   * seconds (core::sweepTime of its azimuth; all 0 for an instantaneous scan). */
  std::vector<float> times;
};

/** \brief How the sensor moves during one sweep: constant velocity over each frame
 * interval (the SE(3) screw of core::SweepMotion), the interval before the reference
 * time for tau < 0 and the one after it for tau >= 0. */
struct SensorSweep {
  double period = 0.0;       ///< seconds per revolution; 0: an instantaneous scan
  double frame_period = 0.1; ///< seconds between frames, > 0
  /** \brief T_prev_cur: the sensor's motion over the interval that ends at the
   * reference time (pose of this frame in the previous one's; p_prev = T p_cur). */
  Eigen::Matrix4d before = Eigen::Matrix4d::Identity();
  /** \brief T_cur_next: over the interval that starts at it. */
  Eigen::Matrix4d after = Eigen::Matrix4d::Identity();

  /** \brief The sensor at time tau relative to the reference, in the reference sensor
   * frame: Exp(tau / frame_period · Log(tau < 0 ? before : after)). */
  Eigen::Matrix4d at(double tau) const;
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
   * \param[in] pose sensor pose in the world at the reference time
   * \param[in] time scene time of the scan (moving objects), seconds
   * \param[in] seed noise seed
   * \param[in] frame frame index (noise key, header.seq)
   * \param[in] sweep the sensor's motion during the sweep (default: instantaneous)
   */
  SimulatedFrame scan(const Eigen::Matrix4d& pose,
                      double time,
                      std::uint64_t seed,
                      std::size_t frame,
                      const SensorSweep& sweep = SensorSweep()) const;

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
