/*
 * pcl_wgicp — a procedural street scene ray-cast with an HDL-64E-like lidar.
 *
 * World: z up, metres. The ground is one plane with a configurable slope; a road
 * follows the ego path (two lanes each way, parking strips, curbs, raised sidewalks)
 * with building façades (with bay windows), poles and signs, trees (trunk + canopy that
 * returns points as a noisy volumetric scatter), parked cars, and moving cars and
 * pedestrians that follow the road with their own speeds. Rays are intersected
 * analytically with planes, boxes, cylinders and ellipsoids; a per- frame broad phase
 * keeps only primitives within range and buckets them by azimuth.
 *
 * The ego path is given as poses (for instance KITTI lidar poses): only x, y and
 * heading are used. The sensor rides on the ground plane at sensor_height with a small
 * deterministic body roll and pitch, so the simulated poses are exact by construction.
 * Frames come at frame_rate_hz. By default a scan is instantaneous; with sweep_period
 * > 0 it is taken over one revolution while the car moves (KITTI's raw scans:
 * sweep_period = 0.1), each column at core::sweepTime of its azimuth from the sensor
 * pose of that time (the continuous ego motion: constant velocity on SE(3) between
 * frames), with each point in the sensor frame of its own time. The frame's pose is the
 * pose at the reference time (mid-sweep, the lidar facing forward), so
 * core::SweepMotion with the exact relative pose deskews a scan exactly.
 * SceneParameters::traffic_vehicles adds dense traffic that moves with the ego car.
 *
 * Everything random comes from counter-based hashes of (seed, frame, beam, column): the
 * same seed gives bit-identical clouds whatever the number of threads.
 */
#pragma once

#include <pcl_wgicp/io/sequence.h>
#include <pcl_wgicp/sim/lidar_model.h>
#include <pcl_wgicp/sim/ray_caster.h>
#include <pcl_wgicp/sim/sequence_writer.h>
#include <pcl_wgicp/sim/street_scene.h>

#include <Eigen/Core>

#include <cstdint>
#include <memory>

namespace pcl_wgicp
{
namespace sim
{

/** \brief Everything the simulator needs. */
struct LidarSimulatorParameters {
  LidarModel lidar;
  SceneParameters scene;
  std::uint64_t seed = 1;      ///< scene layout and per-ray noise
  double sensor_height = 1.73; ///< metres above the road (KITTI's Velodyne)
  double frame_rate_hz = 10.0; ///< frame i is taken at time i / frame_rate_hz
  double body_motion_deg
      = 0.3; ///< amplitude of the car body's roll and pitch oscillation
  /** \brief Seconds per lidar revolution (default 0: instantaneous scans; KITTI's raw
   * scans: 0.1). At most 1 / frame_rate_hz. */
  double sweep_period = 0.0;
};

/** \brief Procedural street scene and lidar ray caster. */
class LidarSimulator
{
public:
  /** \brief Lay out a scene along an ego path.
   * \param[in] path poses whose x, y and heading (rotation of the x axis about z) give
   * the ego path, one per frame (for instance KITTI lidar poses); at least one
   * \param[in] parameters lidar, scene, seed and timing
   * \throws std::invalid_argument for an empty path or nonsensical parameters
   */
  LidarSimulator(const PoseVector& path, const LidarSimulatorParameters& parameters);
  ~LidarSimulator();
  LidarSimulator(const LidarSimulator&) = delete;
  LidarSimulator& operator=(const LidarSimulator&) = delete;

  /** \brief A smooth built-in ego path of n frames (gentle curves, 6–10 m/s at 10 Hz).
   */
  static PoseVector builtinPath(std::size_t n);

  /** \brief n frames counter-clockwise around a circle of the given radius (metres),
   * `step` metres apart along it, starting at the origin heading +x: frame i turned by
   * a_i = i · step / radius about z, at (r sin a_i, r (1 − cos a_i), 0). A loop for
   * mapping and long runs. */
  static PoseVector circlePath(std::size_t n, double radius, double step);

  /** \brief Number of frames. */
  std::size_t size() const;

  /** \brief Pose of frame i's sensor in world coordinates (at its reference time). */
  const Eigen::Matrix4d& getSensorPose(std::size_t i) const;

  /** \brief Pose of the sensor in world coordinates at time getFrameTime(i) + tau: the
   * continuous ego motion, pose_i · Exp(tau · frame_rate_hz · Log(pose_i⁻¹ pose_i+1))
   * for tau >= 0 and with the interval (i - 1, i) for tau < 0 (the first and last frame
   * extrapolate with their one interval; a single frame does not move). A sweep takes
   * the point at time tau from here. */
  Eigen::Matrix4d getSensorPoseAt(std::size_t i, double tau) const;

  /** \brief Exact KITTI-convention poses: pose of frame i in frame 0's lidar
   * coordinates, p_0 = T_i · p_i. */
  PoseVector getPoses() const;

  /** \brief Time of frame i, seconds. */
  double getFrameTime(std::size_t i) const;

  /** \brief Number of static primitives and of moving objects in the scene. */
  std::size_t getNumStaticPrimitives() const;
  std::size_t getNumMovingObjects() const;

  /** \brief Height of the ground plane at (x, y), world metres. */
  double groundHeight(double x, double y) const;

  /** \brief Ray-cast frame i with noise and dropout. Points are ordered by beam (top
   * first), then by azimuth; with sweep_period > 0 each is in the sensor frame of its
   * own time (SimulatedFrame::times). Runs the beams in parallel (common::parallelFor);
   * the result does not depend on the thread count. */
  SimulatedFrame simulateFrame(std::size_t i) const;

  /** \brief Noise-free reference query: the range along a world ray at a time, testing
   * every primitive (no broad phase). Tree canopies are skipped (their returns are
   * random). \param[out] dynamic whether the hit object moves, if not null \return
   * range in metres, or +inf when nothing is hit */
  double castRay(const Eigen::Vector3d& origin,
                 const Eigen::Vector3d& direction,
                 double time,
                 bool* dynamic = nullptr) const;

  /** \brief Parameters in use. */
  const LidarSimulatorParameters& getParameters() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace sim

// The simulator's types under their first names (before the sim namespace).
using sim::LidarModel;
using sim::LidarSimulator;
using sim::LidarSimulatorParameters;
using sim::SceneParameters;
using sim::SimulatedFrame;
using sim::writeSimulatedSequence;

} // namespace pcl_wgicp
