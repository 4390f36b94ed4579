// Tests for the lidar simulator's sweep distortion (LidarSimulatorParameters::
// sweep_period) against core/deskew.h, and for the dense traffic that moves with the
// ego car (SceneParameters::traffic_vehicles).
#include <pcl_wgicp/core/deskew.h>
#include <pcl_wgicp/sim/lidar_simulator.h>
#include <pcl_wgicp/sim/street_scene.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_sim_sweep_traffic
{

using pcl_wgicp::LidarSimulator;
using pcl_wgicp::LidarSimulatorParameters;
using pcl_wgicp::SimulatedFrame;

namespace
{

/** Noise-free, loss-free, tree-free and quick (1° azimuth: 64 × 360 rays). */
LidarSimulatorParameters
exactParameters()
{
  LidarSimulatorParameters params;
  params.lidar.azimuth_step_deg = 1.0;
  params.lidar.range_noise_stddev = 0.0;
  params.lidar.dropout_probability = 0.0;
  params.scene.vegetation = false;
  params.seed = 11;
  return params;
}

/** A straight drive along x at speed m/s, 10 Hz. */
pcl_wgicp::PoseVector
straightPath(std::size_t n, double speed)
{
  pcl_wgicp::PoseVector path;
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T(0, 3) = speed * 0.1 * static_cast<double>(i);
    path.push_back(T);
  }
  return path;
}

std::string
bytesOf(const SimulatedFrame& frame)
{
  std::string bytes;
  for (std::size_t i = 0; i < frame.cloud->size(); ++i) {
    const pcl::PointXYZI& p = (*frame.cloud)[i];
    for (const float v : { p.x, p.y, p.z, p.intensity })
      bytes.append(reinterpret_cast<const char*>(&v), sizeof v);
    bytes.push_back(static_cast<char>(frame.labels[i]));
    const float t = frame.times[i];
    bytes.append(reinterpret_cast<const char*>(&t), sizeof t);
  }
  return bytes;
}

double
quantile(std::vector<double> values, double q)
{
  if (values.empty())
    return std::nan("");
  const std::size_t k
      = std::min(values.size() - 1, static_cast<std::size_t>(q * values.size()));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[k];
}

/** |range of p from the reference origin - castRay along p| for points p in frame i's
 * reference sensor frame, every step-th point with |time| >= min_abs_time. */
std::vector<double>
rangeErrors(const LidarSimulator& sim,
            std::size_t frame,
            const pcl::PointCloud<pcl::PointXYZI>& cloud,
            const std::vector<float>& times,
            double min_abs_time,
            std::size_t step)
{
  const Eigen::Matrix4d& pose = sim.getSensorPose(frame);
  std::vector<double> errors;
  for (std::size_t k = 0; k < cloud.size(); k += step) {
    if (std::abs(times[k]) < min_abs_time)
      continue;
    const Eigen::Vector3d p = cloud[k].getVector3fMap().cast<double>();
    const double range = sim.castRay(pose.topRightCorner<3, 1>(),
                                     pose.topLeftCorner<3, 3>() * p,
                                     sim.getFrameTime(frame));
    errors.push_back(std::abs(range - p.norm()));
  }
  return errors;
}

} // namespace

TEST(SimSweep, PointTimesFollowSweepTime)
{
  LidarSimulatorParameters params = exactParameters();
  params.sweep_period = 0.1;
  const LidarSimulator sim(straightPath(3, 10.0), params);
  const SimulatedFrame scan = sim.simulateFrame(1);
  ASSERT_EQ(scan.times.size(), scan.cloud->size());
  const pcl_wgicp::core::SweepModel model; // the default: KITTI's HDL-64E, 0.1 s
  const double column = 0.1 / 360.0;       // seconds per 1° column
  double first = 1.0, last = -1.0;
  std::size_t forward = 0;
  for (std::size_t k = 0; k < scan.cloud->size(); ++k) {
    const pcl::PointXYZI& p = (*scan.cloud)[k];
    const double t = scan.times[k];
    ASSERT_NEAR(t, pcl_wgicp::core::sweepTime(p.x, p.y, model), 1e-6) << "point " << k;
    first = std::min(first, t);
    last = std::max(last, t);
    // Straight ahead (the lidar faces forward at the reference time): ~0.
    if (p.x > 0.0f && std::abs(std::atan2(p.y, p.x)) < M_PI / 360.0) {
      EXPECT_LT(std::abs(t), column) << "point " << k;
      ++forward;
    }
  }
  EXPECT_GT(forward, 10u);
  // The first column (behind the car, half a column left of straight back) is taken
  // at -period / 2 plus half a column, the last one half a column before +period / 2.
  EXPECT_NEAR(first, -0.05 + 0.5 * column, 1e-6);
  EXPECT_NEAR(last, 0.05 - 0.5 * column, 1e-6);
  // Within each beam, time grows with the column (Velodyne order).
  for (std::size_t k = 1; k < scan.cloud->size(); ++k) {
    if (scan.times[k] < scan.times[k - 1]) {
      EXPECT_LT(scan.times[k], -0.04f) << "a new beam starts at the back, point " << k;
    }
  }

  // Instantaneous scans: every time is 0.
  params.sweep_period = 0.0;
  const LidarSimulator still(straightPath(3, 10.0), params);
  const SimulatedFrame instant = still.simulateFrame(1);
  ASSERT_EQ(instant.times.size(), instant.cloud->size());
  EXPECT_TRUE(std::all_of(
      instant.times.begin(), instant.times.end(), [](float t) { return t == 0.0f; }));
}

TEST(SimSweep, DeskewingWithTheExactMotionUndoesTheDistortion)
{
  // 10 m/s straight ahead on flat ground, no body motion: constant velocity, so
  // core::SweepMotion with the exact relative pose is the exact sensor motion.
  LidarSimulatorParameters params = exactParameters();
  params.scene.dynamic_objects = false;
  params.scene.ground_slope = 0.0;
  params.body_motion_deg = 0.0;
  params.sweep_period = 0.1;
  const pcl_wgicp::PoseVector path = straightPath(4, 10.0);
  const LidarSimulator sim(path, params);
  const std::size_t frame = 2;
  const SimulatedFrame raw = sim.simulateFrame(frame);
  const pcl_wgicp::PoseVector poses = sim.getPoses();
  const Eigen::Matrix4d relative
      = poses[frame - 1].inverse() * poses[frame]; // T_prev_cur
  EXPECT_NEAR(relative(0, 3), 1.0, 1e-9);

  // The sensor moved: at the sweep's start it was half a frame step behind.
  const Eigen::Matrix4d start
      = sim.getSensorPose(frame).inverse() * sim.getSensorPoseAt(frame, -0.05);
  EXPECT_NEAR(start(0, 3), -0.5, 1e-9);
  EXPECT_NEAR(start(1, 3), 0.0, 1e-9);

  pcl::PointCloud<pcl::PointXYZI> deskewed = *raw.cloud;
  const pcl_wgicp::core::SweepMotion motion(relative, 0.1);
  for (pcl::PointXYZI& p : deskewed)
    motion.apply(p.x, p.y, p.z);

  // Deskewed, the points lie where rays from the reference pose hit the scene (the
  // tabulated motion is exact to 0.5 mm at 10 m/s; a few points near occlusion edges
  // are seen from the reference pose behind something else).
  const std::vector<double> fixed
      = rangeErrors(sim, frame, deskewed, raw.times, 0.0, 4);
  ASSERT_GT(fixed.size(), 3000u);
  EXPECT_LT(quantile(fixed, 0.5), 0.002);
  EXPECT_LT(quantile(fixed, 0.9), 0.01);
  // Raw, the points taken at the sweep's start and end (behind the car) are where the
  // sensor was 0.4-0.5 m away from the reference origin: that far from the surface
  // points they measured (the deskewed ones, checked above)...
  std::vector<double> shifts;
  for (std::size_t k = 0; k < raw.cloud->size(); ++k)
    if (std::abs(raw.times[k]) >= 0.04)
      shifts.push_back(
          ((*raw.cloud)[k].getVector3fMap() - deskewed[k].getVector3fMap()).norm());
  ASSERT_GT(shifts.size(), 1000u);
  EXPECT_GT(quantile(shifts, 0.01), 0.39);
  EXPECT_LT(quantile(shifts, 0.99), 0.51);
  // ...which a surface shows where it faces the motion (the ground and the façades
  // along the street slide within themselves): 10 cm or more off for several per cent
  // of those points raw, for almost none deskewed.
  const std::vector<double> raw_ends
      = rangeErrors(sim, frame, *raw.cloud, raw.times, 0.04, 1);
  const std::vector<double> fixed_ends
      = rangeErrors(sim, frame, deskewed, raw.times, 0.04, 1);
  auto fractionOver = [](const std::vector<double>& errors, double limit) {
    return static_cast<double>(std::count_if(
               errors.begin(), errors.end(), [&](double e) { return e > limit; }))
           / static_cast<double>(errors.size());
  };
  EXPECT_GT(fractionOver(raw_ends, 0.1), 0.05);
  EXPECT_GT(quantile(raw_ends, 0.97), 0.3);
  EXPECT_LT(fractionOver(fixed_ends, 0.1), 0.01);
  EXPECT_LT(quantile(fixed_ends, 0.97), 0.002);

  // The instantaneous scan of the same frame is what the deskewed one approximates:
  // about as many points, and the same ones straight ahead (taken at time ~0).
  params.sweep_period = 0.0;
  const LidarSimulator instant_sim(path, params);
  const SimulatedFrame instant = instant_sim.simulateFrame(frame);
  EXPECT_NEAR(static_cast<double>(instant.cloud->size()),
              static_cast<double>(raw.cloud->size()),
              0.02 * raw.cloud->size());
  const std::vector<double> instant_errors
      = rangeErrors(sim, frame, *instant.cloud, instant.times, 0.0, 4);
  EXPECT_LT(quantile(instant_errors, 0.99), 1e-3);
}

TEST(SimSweep, EveryPointLiesOnTheRayOfItsOwnTime)
{
  // The curvy built-in drive with body motion, moving cars, pedestrians and traffic:
  // each point is reproduced by a noise-free ray from the sensor pose of its own time
  // against the scene at that time (the broad phase misses nothing, moving objects are
  // placed exactly per column).
  LidarSimulatorParameters params = exactParameters();
  params.scene.moving_cars_per_100m = 6.0;
  params.scene.pedestrians_per_100m = 10.0;
  params.scene.traffic_vehicles = 8;
  params.sweep_period = 0.1;
  const LidarSimulator sim(LidarSimulator::builtinPath(6), params);
  for (const std::size_t frame : { std::size_t(0), std::size_t(3), std::size_t(5) }) {
    const SimulatedFrame scan = sim.simulateFrame(frame);
    std::size_t good = 0, checked = 0, dynamic_points = 0, mismatch = 0;
    for (std::size_t k = 0; k < scan.cloud->size(); k += 3) {
      const Eigen::Vector3d p = (*scan.cloud)[k].getVector3fMap().cast<double>();
      const Eigen::Matrix4d pose = sim.getSensorPoseAt(frame, scan.times[k]);
      bool dynamic = false;
      const double range = sim.castRay(pose.topRightCorner<3, 1>(),
                                       pose.topLeftCorner<3, 3>() * p,
                                       sim.getFrameTime(frame) + scan.times[k],
                                       &dynamic);
      ++checked;
      dynamic_points += scan.labels[k];
      if (std::abs(range - p.norm()) < 1e-3) {
        ++good;
        mismatch += dynamic != (scan.labels[k] == 1);
      }
    }
    EXPECT_GT(static_cast<double>(good) / checked, 0.999) << "frame " << frame;
    EXPECT_EQ(mismatch, 0u) << "frame " << frame;
    EXPECT_GT(dynamic_points, 100u) << "frame " << frame;
  }
}

TEST(SimSweep, ASweepWithoutMotionIsTheInstantaneousScan)
{
  // One frame: the ego stands still, the static scene is the same at every time.
  LidarSimulatorParameters params = exactParameters();
  params.scene.dynamic_objects = false;
  const pcl_wgicp::PoseVector path = straightPath(1, 0.0);
  const LidarSimulator instant(path, params);
  params.sweep_period = 0.1;
  const LidarSimulator sweep(path, params);
  SimulatedFrame a = instant.simulateFrame(0), b = sweep.simulateFrame(0);
  EXPECT_TRUE(sweep.getSensorPoseAt(0, 0.05).isApprox(sweep.getSensorPose(0), 0.0));
  b.times.assign(b.times.size(), 0.0f);
  EXPECT_GT(a.cloud->size(), 10000u);
  EXPECT_TRUE(bytesOf(a) == bytesOf(b));
}

TEST(SimSweep, InvalidSweepPeriodsThrow)
{
  const pcl_wgicp::PoseVector path = straightPath(2, 5.0);
  for (const double period : { -1.0, 0.2, std::nan(""), HUGE_VAL }) {
    LidarSimulatorParameters params = exactParameters();
    params.sweep_period = period;
    EXPECT_THROW(LidarSimulator(path, params), std::invalid_argument) << period;
  }
  LidarSimulatorParameters params = exactParameters();
  params.sweep_period = 0.1; // one frame interval at 10 Hz: fine
  EXPECT_NO_THROW(LidarSimulator(path, params));
  params.frame_rate_hz = 20.0;
  EXPECT_THROW(LidarSimulator(path, params), std::invalid_argument);
}

TEST(SimTraffic, VehiclesMoveWithTheEgo)
{
  // Only the traffic moves; the lidar keeps returns down to 0.1 m, so a car that came
  // near the sensor would show.
  LidarSimulatorParameters params = exactParameters();
  params.scene.dynamic_objects = false;
  params.scene.traffic_vehicles = 8;
  params.lidar.min_range = 0.1;
  const pcl_wgicp::PoseVector path = LidarSimulator::builtinPath(4);
  for (const double sweep : { 0.0, 0.1 }) {
    params.sweep_period = sweep;
    const LidarSimulator sim(path, params);
    EXPECT_EQ(sim.getNumMovingObjects(), 8u);
    std::vector<Eigen::Vector3d> centroids;
    for (std::size_t frame = 0; frame < sim.size(); ++frame) {
      const SimulatedFrame scan = sim.simulateFrame(frame);
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      std::size_t dynamic = 0;
      double nearest = HUGE_VAL;
      for (std::size_t k = 0; k < scan.cloud->size(); ++k) {
        const Eigen::Vector3d p = (*scan.cloud)[k].getVector3fMap().cast<double>();
        nearest = std::min(nearest, p.norm());
        if (scan.labels[k] == 1) {
          sum += p;
          ++dynamic;
        }
      }
      EXPECT_GT(dynamic, 2000u) << "frame " << frame << ", sweep " << sweep;
      EXPECT_GT(nearest, 1.5) << "frame " << frame << ", sweep " << sweep;
      centroids.push_back(sum / static_cast<double>(std::max<std::size_t>(dynamic, 1)));
    }
    const pcl_wgicp::PoseVector poses = sim.getPoses();
    for (std::size_t frame = 1; frame < sim.size(); ++frame) {
      const double ego = (poses[frame].topRightCorner<3, 1>()
                          - poses[frame - 1].topRightCorner<3, 1>())
                             .norm();
      EXPECT_GT(ego, 0.55);
      EXPECT_LT((centroids[frame] - centroids[frame - 1]).norm(), 0.3)
          << "frame " << frame << ", sweep " << sweep;
    }
  }
}

TEST(SimTraffic, VehiclesNeverTouchEachOtherOrTheEgo)
{
  // A straight road along x, the ego at 5 m/s in the inner right lane for 120 s: the
  // cars' footprints (axis-aligned here) never overlap each other or the ego car's.
  pcl_wgicp::SceneParameters scene;
  scene.dynamic_objects = false;
  scene.traffic_vehicles = 30;
  std::vector<Eigen::Vector2d> line;
  for (double x = -200.0; x <= 1000.0; x += 2.0)
    line.emplace_back(x, 0.0);
  pcl_wgicp::sim::EgoTrack ego;
  ego.lateral = -0.5 * scene.lane_width;
  for (int i = 0; i < 1200; ++i)
    ego.points.emplace_back(0.5 * i, 0.0);
  const pcl_wgicp::sim::StreetScene street(
      scene, 5, pcl_wgicp::sim::GroundPlane(), line, ego);
  ASSERT_EQ(street.movers().size(), 30u);
  EXPECT_NEAR(street.egoArcLength(0.0), 200.0, 1e-9);
  EXPECT_NEAR(street.egoArcLength(12.35), 200.0 + 5.0 * 12.35, 1e-9);
  struct Footprint {
    Eigen::Vector2d c, half;
  };
  double closest_gap = HUGE_VAL;
  for (double t = 0.0; t < 120.0; t += 0.7) {
    std::vector<Footprint> cars;
    for (std::size_t k = 0; k < street.movers().size(); ++k) {
      std::vector<pcl_wgicp::sim::Primitive> shapes;
      ASSERT_TRUE(street.placeMover(k, t, shapes));
      ASSERT_FALSE(shapes.empty());
      EXPECT_TRUE(shapes.front().dynamic);
      cars.push_back(
          { shapes.front().center.head<2>(), shapes.front().half.head<2>() });
    }
    cars.push_back(
        { Eigen::Vector2d(5.0 * t, ego.lateral), Eigen::Vector2d(2.4, 0.95) });
    for (std::size_t a = 0; a < cars.size(); ++a)
      for (std::size_t b = a + 1; b < cars.size(); ++b) {
        const Eigen::Vector2d gap
            = (cars[a].c - cars[b].c).cwiseAbs() - cars[a].half - cars[b].half;
        EXPECT_TRUE(gap.x() > 0.0 || gap.y() > 0.0)
            << "cars " << a << " and " << b << " overlap at t = " << t;
        if (gap.y() <= 0.0) // same lane
          closest_gap = std::min(closest_gap, gap.x());
      }
  }
  // Bumper to bumper: 2-3 m apart, drifting by up to ±0.5 m each.
  EXPECT_GT(closest_gap, 0.9);
  EXPECT_LT(closest_gap, 2.0);
}

TEST(SimTraffic, DeterministicForASeedWhateverTheThreadCount)
{
  LidarSimulatorParameters params = exactParameters();
  params.lidar.range_noise_stddev = 0.02;
  params.lidar.dropout_probability = 0.02;
  params.scene.traffic_vehicles = 6;
  params.sweep_period = 0.1;
  const pcl_wgicp::PoseVector path = LidarSimulator::builtinPath(3);
  const LidarSimulator a(path, params), b(path, params);
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const std::string one = bytesOf(a.simulateFrame(1));
  omp_set_num_threads(std::max(2, threads));
  const std::string many = bytesOf(b.simulateFrame(1));
  omp_set_num_threads(threads);
  EXPECT_GT(one.size(), 100000u);
  EXPECT_TRUE(one == many) << "frame 1 differs between 1 and several threads";
  params.seed = 12;
  const LidarSimulator c(path, params);
  EXPECT_FALSE(bytesOf(c.simulateFrame(1)) == one);
}

TEST(SimTraffic, InvalidTrafficThrows)
{
  const pcl_wgicp::PoseVector path = straightPath(2, 5.0);
  LidarSimulatorParameters params = exactParameters();
  params.scene.traffic_vehicles = -1;
  EXPECT_THROW(LidarSimulator(path, params), std::invalid_argument);
  params = exactParameters();
  params.scene.traffic_vehicles = 4;
  params.scene.traffic_drift = 1.0; // half the smallest gap: cars could touch
  EXPECT_THROW(LidarSimulator(path, params), std::invalid_argument);
  params = exactParameters();
  params.scene.traffic_gap_max = 1.0; // below the minimum
  EXPECT_THROW(LidarSimulator(path, params), std::invalid_argument);
  params = exactParameters();
  params.scene.traffic_drift_period = 0.0;
  EXPECT_THROW(LidarSimulator(path, params), std::invalid_argument);
}

} // namespace test_sim_sweep_traffic
