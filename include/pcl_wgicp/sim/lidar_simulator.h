/*
 * pcl_wgicp — a procedural street scene ray-cast with an HDL-64E-like lidar.
 *
 * World: z up, metres. The ground is one plane with a configurable slope; a road follows the ego
 * path (two lanes each way, parking strips, curbs, raised sidewalks) with building façades (with
 * bay windows), poles and signs, trees (trunk + canopy that returns points as a noisy volumetric
 * scatter), parked cars, and moving cars and pedestrians that follow the road with their own
 * speeds. Rays are intersected analytically with planes, boxes, cylinders and ellipsoids; a per-
 * frame broad phase keeps only primitives within range and buckets them by azimuth.
 *
 * The ego path is given as poses (for instance KITTI lidar poses): only x, y and heading are used.
 * The sensor rides on the ground plane at sensor_height with a small deterministic body roll and
 * pitch, so the simulated poses are exact by construction. Scans are instantaneous (no motion
 * distortion) at frame_rate_hz.
 *
 * Everything random comes from counter-based hashes of (seed, frame, beam, column): the same seed
 * gives bit-identical clouds whatever the number of OpenMP threads.
 */
#pragma once

#include <pcl_wgicp/io/sequence.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace pcl_wgicp {

/** \brief The beam pattern and noise of the simulated lidar. */
struct LidarModel {
  /** \brief Number of beams (default 64). */
  int num_beams = 64;
  /** \brief Elevation of the top beam in degrees (default +2.0). */
  double max_elevation_deg = 2.0;
  /** \brief Elevation of the bottom beam in degrees (default −24.9). */
  double min_elevation_deg = -24.9;
  /** \brief HDL-64E two-block spacing (default true): the upper half of the beams from the top
    * down to −8.33° (1/3° apart), the lower half from −8.83° to the bottom (1/2° apart). With an
    * odd beam count or false, beams are spaced uniformly. */
  bool hdl64_blocks = true;
  /** \brief Horizontal angle between firings in degrees (default 0.17; coarser is faster). */
  double azimuth_step_deg = 0.17;
  /** \brief Returns closer than this are discarded, metres (default 2.5: the ego car). */
  double min_range = 2.5;
  /** \brief Returns beyond this are lost, metres (default 100). */
  double max_range = 100.0;
  /** \brief Standard deviation of the Gaussian range noise, metres (default 0.02). */
  double range_noise_stddev = 0.02;
  /** \brief Probability that a return is lost (default 0.02); grazing hits are lost more often
    * (up to +0.3 at 90° incidence) unless this is 0. */
  double dropout_probability = 0.02;

  /** \brief Beam elevations in radians, top beam first. */
  std::vector<double>
  beamElevations() const;

  /** \brief Number of firings per revolution. */
  int
  numColumns() const;
};

/** \brief Layout and content of the procedural street. Lateral offsets u are measured from the
  * road centre line, positive to the left of the direction of travel. */
struct SceneParameters {
  double lane_width = 3.25;          ///< metres; two lanes each way
  double parking_width = 2.2;        ///< parking strip between the outer lane and the curb
  double sidewalk_width = 3.5;       ///< raised sidewalk behind the curb
  double curb_height = 0.13;         ///< metres
  double ground_slope = 0.02;        ///< rise per metre of the ground plane (0.02 = 2 %)
  double slope_direction_deg = 30.0; ///< direction of steepest ascent in the world x-y plane
  double building_fraction = 0.8;    ///< fraction of the street front with a façade
  double parked_car_fraction = 0.5;  ///< fraction of the parking strips with a parked car
  double pole_spacing = 30.0;        ///< mean metres between poles, per side
  double tree_spacing = 14.0;        ///< mean metres between trees, per side
  bool vegetation = true;            ///< trees on or off
  bool dynamic_objects = true;       ///< moving cars and pedestrians on or off
  double moving_cars_per_100m = 2.0; ///< over all four lanes
  double pedestrians_per_100m = 3.0; ///< over both sidewalks
};

/** \brief Everything the simulator needs. */
struct LidarSimulatorParameters {
  LidarModel lidar;
  SceneParameters scene;
  std::uint64_t seed = 1;      ///< scene layout and per-ray noise
  double sensor_height = 1.73; ///< metres above the road (KITTI's Velodyne)
  double frame_rate_hz = 10.0; ///< frame i is taken at time i / frame_rate_hz
  double body_motion_deg = 0.3;///< amplitude of the car body's roll and pitch oscillation
};

/** \brief One simulated scan in the sensor frame and its per-point labels. */
struct SimulatedFrame {
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud; ///< x forward, y left, z up; intensity in [0, 1]
  std::vector<std::uint8_t> labels;           ///< per point: 0 static, 1 dynamic (moving object)
};

/** \brief Procedural street scene and lidar ray caster. */
class LidarSimulator {
public:
  /** \brief Lay out a scene along an ego path.
    * \param[in] path poses whose x, y and heading (rotation of the x axis about z) give the ego
    *            path, one per frame (for instance KITTI lidar poses); at least one
    * \param[in] parameters lidar, scene, seed and timing
    * \throws std::invalid_argument for an empty path or nonsensical parameters
    */
  LidarSimulator(const PoseVector& path, const LidarSimulatorParameters& parameters);
  ~LidarSimulator();
  LidarSimulator(const LidarSimulator&) = delete;
  LidarSimulator&
  operator=(const LidarSimulator&) = delete;

  /** \brief A smooth built-in ego path of n frames (gentle curves, 6–10 m/s at 10 Hz). */
  static PoseVector
  builtinPath(std::size_t n);

  /** \brief Number of frames. */
  std::size_t
  size() const;

  /** \brief Pose of frame i's sensor in world coordinates. */
  const Eigen::Matrix4d&
  getSensorPose(std::size_t i) const;

  /** \brief Exact KITTI-convention poses: pose of frame i in frame 0's lidar coordinates,
    * p_0 = T_i · p_i. */
  PoseVector
  getPoses() const;

  /** \brief Time of frame i, seconds. */
  double
  getFrameTime(std::size_t i) const;

  /** \brief Number of static primitives and of moving objects in the scene. */
  std::size_t
  getNumStaticPrimitives() const;
  std::size_t
  getNumMovingObjects() const;

  /** \brief Height of the ground plane at (x, y), world metres. */
  double
  groundHeight(double x, double y) const;

  /** \brief Ray-cast frame i with noise and dropout. Points are ordered by beam (top first), then
    * by azimuth. Uses OpenMP over beams; the result does not depend on the thread count. */
  SimulatedFrame
  simulateFrame(std::size_t i) const;

  /** \brief Noise-free reference query: the range along a world ray at a time, testing every
    * primitive (no broad phase). Tree canopies are skipped (their returns are random).
    * \param[out] dynamic whether the hit object moves, if not null
    * \return range in metres, or +inf when nothing is hit */
  double
  castRay(const Eigen::Vector3d& origin,
          const Eigen::Vector3d& direction,
          double time,
          bool* dynamic = nullptr) const;

  /** \brief Parameters in use. */
  const LidarSimulatorParameters&
  getParameters() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/** \brief Simulate every frame and write the KITTI layout into folder: velodyne/NNNNNN.bin,
  * labels/NNNNNN.label (one uint8 a point, 0 static / 1 dynamic, in the .bin's order), poses.txt
  * (exact, frame 0's lidar coordinates) and times.txt (seconds).
  * \param[in] progress called after each frame with (frames done, total), may be empty
  * \throws SequenceError when a file cannot be written
  */
void
writeSimulatedSequence(const LidarSimulator& simulator,
                       const std::string& folder,
                       const std::function<void(std::size_t, std::size_t)>& progress = {});

} // namespace pcl_wgicp
