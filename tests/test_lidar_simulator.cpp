// Tests for pcl_wgicp/sim/lidar_simulator.h: determinism, exact poses, labels, beam
// pattern, and re-registration of simulated frames from the true pose.
#include "test_data.h"

#include <pcl_wgicp/io/sequence.h>
#include <pcl_wgicp/sim/lidar_simulator.h>
#include <pcl_wgicp/wgicp.h>

#include <pcl/filters/voxel_grid.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

// This file's own namespace: the unity build compiles several test files together.
namespace test_lidar_simulator
{

namespace fs = std::filesystem;
using pcl_wgicp::LidarSimulator;
using pcl_wgicp::LidarSimulatorParameters;

namespace
{

/** A quick lidar: 1° azimuth (64 × 360 rays) keeps every test well under a second a
 * frame. */
LidarSimulatorParameters
quickParameters()
{
  LidarSimulatorParameters params;
  params.lidar.azimuth_step_deg = 1.0;
  params.seed = 7;
  return params;
}

/** Noise-free, loss-free, tree-free: every point must be reproduced by castRay exactly.
 */
LidarSimulatorParameters
exactParameters()
{
  LidarSimulatorParameters params = quickParameters();
  params.lidar.range_noise_stddev = 0.0;
  params.lidar.dropout_probability = 0.0;
  params.scene.vegetation = false;
  params.scene.moving_cars_per_100m = 6.0;
  params.scene.pedestrians_per_100m = 10.0;
  return params;
}

std::string
bytesOf(const pcl_wgicp::SimulatedFrame& frame)
{
  // The fields only: PCL's point padding is not part of the output (and its
  // bytes differed between runs in the clang/ThreadSanitizer build).
  std::string bytes;
  bytes.reserve(frame.cloud->size() * 17);
  for (std::size_t i = 0; i < frame.cloud->size(); ++i) {
    const pcl::PointXYZI& p = (*frame.cloud)[i];
    for (const float v : { p.x, p.y, p.z, p.intensity })
      bytes.append(reinterpret_cast<const char*>(&v), sizeof v);
    bytes.push_back(static_cast<char>(frame.labels[i]));
  }
  return bytes;
}

std::string
readBytes(const fs::path& path)
{
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

class TempDir
{
public:
  TempDir()
  {
    const auto* info = testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path()
            / ("pcl_wgicp_sim_" + std::string(info->name()) + "_"
               + std::to_string(::getpid()));
    fs::remove_all(path_);
  }
  ~TempDir()
  {
    fs::remove_all(path_);
  }
  fs::path operator/(const std::string& name) const
  {
    return path_ / name;
  }

private:
  fs::path path_;
};

/** Fraction of points whose range castRay reproduces within tol, casting along the ray
 * that the given KITTI pose (frame 0 coordinates) says the point was measured on. */
double
fractionReproduced(const LidarSimulator& sim,
                   std::size_t frame,
                   const Eigen::Matrix4d& pose_in_0,
                   const pcl_wgicp::SimulatedFrame& scan,
                   double tol,
                   std::size_t* dynamic_mismatch)
{
  const Eigen::Matrix4d world = sim.getSensorPose(0) * pose_in_0;
  const Eigen::Vector3d origin = world.topRightCorner<3, 1>();
  std::size_t good = 0, checked = 0;
  if (dynamic_mismatch)
    *dynamic_mismatch = 0;
  for (std::size_t k = 0; k < scan.cloud->size(); k += 5) {
    const Eigen::Vector3d p = (*scan.cloud)[k].getVector3fMap().cast<double>();
    bool dynamic = false;
    const double range = sim.castRay(
        origin, world.topLeftCorner<3, 3>() * p, sim.getFrameTime(frame), &dynamic);
    ++checked;
    if (std::abs(range - p.norm()) < tol) {
      ++good;
      if (dynamic_mismatch && dynamic != (scan.labels[k] == 1))
        ++*dynamic_mismatch;
    }
  }
  return static_cast<double>(good) / static_cast<double>(checked);
}

} // namespace

TEST(LidarSimulator, BeamPatternIsHdl64Like)
{
  const pcl_wgicp::LidarModel model;
  const std::vector<double> el = model.beamElevations();
  ASSERT_EQ(el.size(), 64u);
  EXPECT_NEAR(el.front() * 180.0 / M_PI, 2.0, 1e-9);
  EXPECT_NEAR(el.back() * 180.0 / M_PI, -24.9, 1e-9);
  EXPECT_NEAR((el[0] - el[1]) * 180.0 / M_PI, 10.33 / 31.0, 1e-9); // upper block ~1/3°
  EXPECT_NEAR(
      (el[32] - el[33]) * 180.0 / M_PI, 16.07 / 31.0, 1e-9); // lower block ~1/2°
  EXPECT_TRUE(std::is_sorted(el.rbegin(), el.rend()));
  EXPECT_EQ(model.numColumns(), 2118); // 0.17° azimuth step
}

TEST(LidarSimulator, FrameLooksLikeAStreetScan)
{
  LidarSimulatorParameters params = quickParameters();
  const LidarSimulator sim(LidarSimulator::builtinPath(5), params);
  EXPECT_GT(sim.getNumStaticPrimitives(), 100u);
  EXPECT_GT(sim.getNumMovingObjects(), 0u);
  const pcl_wgicp::SimulatedFrame scan = sim.simulateFrame(2);
  ASSERT_EQ(scan.cloud->size(), scan.labels.size());
  // Most of the 64 × 360 rays return, a few are lost or go to the sky.
  EXPECT_GT(scan.cloud->size(), 64u * 360u / 2);
  EXPECT_LT(scan.cloud->size(), 64u * 360u);
  double max_range = 0.0, lowest = 0.0;
  std::vector<double> near_road_z;
  for (const auto& p : *scan.cloud) {
    const double r = p.getVector3fMap().norm();
    max_range = std::max(max_range, r);
    const double el = std::asin(p.z / r) * 180.0 / M_PI;
    EXPECT_GE(el, -24.9 - 0.1);
    EXPECT_LE(el, 2.0 + 0.1);
    EXPECT_GE(p.intensity, 0.0f);
    EXPECT_LE(p.intensity, 1.0f);
    EXPECT_GE(r, params.lidar.min_range - 1e-3);
    lowest = std::min(lowest, static_cast<double>(p.z));
    if (r < 8.0 && std::abs(p.y) < 2.0)
      near_road_z.push_back(p.z);
  }
  EXPECT_LT(max_range, params.lidar.max_range);
  EXPECT_GT(max_range, 30.0);
  // The road just around the car lies 1.73 m below the sensor (slope, body motion,
  // noise: 5 cm).
  ASSERT_GT(near_road_z.size(), 50u);
  std::nth_element(near_road_z.begin(),
                   near_road_z.begin() + near_road_z.size() / 2,
                   near_road_z.end());
  EXPECT_NEAR(near_road_z[near_road_z.size() / 2], -1.73, 0.05);
}

TEST(LidarSimulator, SameSeedSameBytesWhateverTheThreadCount)
{
  const LidarSimulatorParameters params = quickParameters();
  const pcl_wgicp::PoseVector path = LidarSimulator::builtinPath(4);
  const LidarSimulator a(path, params), b(path, params);
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const pcl_wgicp::SimulatedFrame frame_one = a.simulateFrame(3);
  omp_set_num_threads(std::max(2, threads));
  const pcl_wgicp::SimulatedFrame frame_many = b.simulateFrame(3);
  omp_set_num_threads(threads);
  const std::string one = bytesOf(frame_one), many = bytesOf(frame_many);
  EXPECT_GT(one.size(), 100000u);
  EXPECT_TRUE(one == many) << "frame 3 differs between 1 and several threads";

  LidarSimulatorParameters other = params;
  other.seed = 8;
  const LidarSimulator c(path, other);
  EXPECT_FALSE(bytesOf(c.simulateFrame(3)) == one)
      << "a different seed gave the same scan";

  // Files written twice are byte-identical.
  TempDir dir;
  pcl_wgicp::writeSimulatedSequence(a, (dir / "x").string());
  pcl_wgicp::writeSimulatedSequence(b, (dir / "y").string());
  for (const char* name :
       { "poses.txt", "times.txt", "velodyne/000002.bin", "labels/000002.label" }) {
    const std::string x = readBytes(dir / "x" / name), y = readBytes(dir / "y" / name);
    EXPECT_FALSE(x.empty()) << name;
    EXPECT_TRUE(x == y) << name << " differs";
  }
}

TEST(LidarSimulator, WrittenPosesAreExact)
{
  const LidarSimulator sim(LidarSimulator::builtinPath(12), exactParameters());
  TempDir dir;
  std::size_t calls = 0;
  pcl_wgicp::writeSimulatedSequence(
      sim, (dir / "seq").string(), [&](std::size_t done, std::size_t total) {
        EXPECT_EQ(total, 12u);
        EXPECT_EQ(done, ++calls);
      });
  EXPECT_EQ(calls, 12u);
  const pcl_wgicp::PoseVector poses
      = pcl_wgicp::loadKittiPoses((dir / "seq" / "poses.txt").string());
  ASSERT_EQ(poses.size(), 12u);
  EXPECT_TRUE(poses[0].isIdentity(0.0));
  const pcl_wgicp::LidarSequence sequence((dir / "seq").string());
  ASSERT_EQ(sequence.size(), 12u);
  for (const std::size_t frame : { std::size_t(0), std::size_t(5), std::size_t(11) }) {
    pcl_wgicp::SimulatedFrame scan;
    scan.cloud = sequence.load(frame);
    const std::string labels = readBytes(dir / "seq" / "labels"
                                         / (frame == 0   ? "000000.label"
                                            : frame == 5 ? "000005.label"
                                                         : "000011.label"));
    ASSERT_EQ(labels.size(), scan.cloud->size());
    scan.labels.assign(labels.begin(), labels.end());
    // Every point lies where a noise-free ray along its direction, from the pose in
    // poses.txt, hits the scene (1 mm: float storage of ranges up to 100 m)...
    std::size_t dynamic_mismatch = 0;
    EXPECT_GT(
        fractionReproduced(sim, frame, poses[frame], scan, 1e-3, &dynamic_mismatch),
        0.999)
        << "frame " << frame;
    EXPECT_EQ(dynamic_mismatch, 0u);
    // ...and a pose 2 cm off along each axis does not explain the scan.
    Eigen::Matrix4d off = poses[frame];
    off.topRightCorner<3, 1>() += Eigen::Vector3d(0.02, 0.02, 0.02);
    EXPECT_LT(fractionReproduced(sim, frame, off, scan, 1e-3, nullptr), 0.1)
        << "frame " << frame;
  }
  // Frame spacing of the built-in drive: 6–10 m/s at 10 Hz.
  const double step
      = (poses[1].topRightCorner<3, 1>() - poses[0].topRightCorner<3, 1>()).norm();
  EXPECT_GT(step, 0.55);
  EXPECT_LT(step, 1.05);
}

TEST(LidarSimulator, MovingObjectsAreLabelledDynamic)
{
  LidarSimulatorParameters params = exactParameters();
  const LidarSimulator sim(LidarSimulator::builtinPath(30), params);
  std::size_t dynamic_points = 0;
  for (const std::size_t frame : { std::size_t(0), std::size_t(15), std::size_t(29) }) {
    const auto scan = sim.simulateFrame(frame);
    dynamic_points += static_cast<std::size_t>(
        std::count(scan.labels.begin(), scan.labels.end(), 1));
    for (const std::uint8_t l : scan.labels)
      ASSERT_LE(l, 1);
  }
  EXPECT_GT(dynamic_points, 50u);

  params.scene.dynamic_objects = false;
  const LidarSimulator still(LidarSimulator::builtinPath(30), params);
  EXPECT_EQ(still.getNumMovingObjects(), 0u);
  const auto scan = still.simulateFrame(15);
  EXPECT_EQ(std::count(scan.labels.begin(), scan.labels.end(), 1), 0);
}

TEST(LidarSimulator, KittiTrajectoryDrivesTheEgo)
{
  PCL_WGICP_REQUIRE_DATA("kitti_odometry_poses/00.txt");
  pcl_wgicp::PoseVector camera = pcl_wgicp::loadKittiPoses(
      pcl_wgicp_test::dataPath("kitti_odometry_poses/00.txt"));
  camera.resize(40);
  const pcl_wgicp::PoseVector lidar
      = pcl_wgicp::cameraToLidarPoses(camera, pcl_wgicp::kitti00VelodyneToCamera());
  const LidarSimulator sim(lidar, quickParameters());
  const pcl_wgicp::PoseVector poses = sim.getPoses();
  ASSERT_EQ(poses.size(), 40u);
  for (std::size_t i = 1; i < 40; ++i) {
    // Same horizontal motion as KITTI (the height follows the simulated ground plane
    // instead).
    const Eigen::Vector3d kitti
        = (lidar[i - 1].inverse() * lidar[i]).topRightCorner<3, 1>();
    const Eigen::Vector3d ours
        = (poses[i - 1].inverse() * poses[i]).topRightCorner<3, 1>();
    EXPECT_NEAR(ours.head<2>().norm(), kitti.head<2>().norm(), 0.02) << "frame " << i;
  }
  EXPECT_GT(sim.simulateFrame(39).cloud->size(), 10000u);
}

TEST(LidarSimulator, InvalidParametersThrow)
{
  EXPECT_THROW(LidarSimulator(pcl_wgicp::PoseVector{}, quickParameters()),
               std::invalid_argument);
  LidarSimulatorParameters bad = quickParameters();
  bad.lidar.azimuth_step_deg = 0.0;
  EXPECT_THROW(LidarSimulator(LidarSimulator::builtinPath(2), bad),
               std::invalid_argument);
  bad = quickParameters();
  bad.lidar.dropout_probability = 1.0;
  EXPECT_THROW(LidarSimulator(LidarSimulator::builtinPath(2), bad),
               std::invalid_argument);
  bad = quickParameters();
  bad.lidar.max_range = 1.0;
  EXPECT_THROW(LidarSimulator(LidarSimulator::builtinPath(2), bad),
               std::invalid_argument);
}

TEST(LidarSimulator, ReRegistrationFromTheTruePoseStaysPut)
{
  // Full-resolution scans (0.17°), static scene, real noise: two frames 2 apart.
  LidarSimulatorParameters params;
  params.seed = 3;
  params.scene.dynamic_objects = false;
  const LidarSimulator sim(LidarSimulator::builtinPath(3), params);
  const pcl_wgicp::PoseVector poses = sim.getPoses();
  const Eigen::Matrix4d truth = poses[0].inverse() * poses[2]; // frame 2 → frame 0
  auto downsample = [](const pcl::PointCloud<pcl::PointXYZI>::Ptr& cloud) {
    pcl::PointCloud<pcl::PointXYZI>::Ptr out(new pcl::PointCloud<pcl::PointXYZI>);
    pcl::VoxelGrid<pcl::PointXYZI> grid;
    grid.setLeafSize(0.4f, 0.4f, 0.4f);
    grid.setInputCloud(cloud);
    grid.filter(*out);
    return out;
  };
  const auto target = downsample(sim.simulateFrame(0).cloud);
  const auto source = downsample(sim.simulateFrame(2).cloud);
  pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZI, pcl::PointXYZI>
      reg;
  reg.setNumberOfThreads(2);
  reg.setMaxCorrespondenceDistance(1.0);
  reg.setInputSource(source);
  reg.setInputTarget(target);
  pcl::PointCloud<pcl::PointXYZI> aligned;
  reg.align(aligned, truth.cast<float>());
  ASSERT_TRUE(reg.hasConverged());
  const Eigen::Matrix4d error
      = truth.inverse() * reg.getFinalTransformation().cast<double>();
  const double angle_deg
      = Eigen::AngleAxisd(Eigen::Matrix3d(error.topLeftCorner<3, 3>())).angle() * 180.0
        / M_PI;
  EXPECT_LT((error.topRightCorner<3, 1>().norm()), 0.02);
  EXPECT_LT(angle_deg, 0.1);

  // From a guess 0.3 m and 1° off, it comes back to the same accuracy.
  Eigen::Matrix4d guess = truth;
  guess.topLeftCorner<3, 3>()
      = Eigen::AngleAxisd(M_PI / 180.0, Eigen::Vector3d(0.2, 0.3, 1.0).normalized())
            .toRotationMatrix()
        * guess.topLeftCorner<3, 3>();
  guess.topRightCorner<3, 1>() += Eigen::Vector3d(0.2, -0.2, 0.1);
  reg.align(aligned, guess.cast<float>());
  ASSERT_TRUE(reg.hasConverged());
  const Eigen::Matrix4d error2
      = truth.inverse() * reg.getFinalTransformation().cast<double>();
  EXPECT_LT((error2.topRightCorner<3, 1>().norm()), 0.02);
  EXPECT_LT(Eigen::AngleAxisd(Eigen::Matrix3d(error2.topLeftCorner<3, 3>())).angle()
                * 180.0 / M_PI,
            0.1);
}

} // namespace test_lidar_simulator
