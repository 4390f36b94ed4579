// odometry::Odometry on a short simulated drive with exact poses: it follows the truth,
// guesses with constant velocity, reuses covariances without changing the result, runs
// with weights and rejection, records every frame, and refuses bad frames.
#include <pcl_wgicp/eval/odometry_metrics.h>
#include <pcl_wgicp/model_path.h>
#include <pcl_wgicp/odometry/odometry.h>
#include <pcl_wgicp/sim/lidar_simulator.h>
#include <pcl_wgicp/train/dataset.h>
#include <pcl_wgicp/wgicp.h>

#include <pcl/filters/voxel_grid.h>

#include <gtest/gtest.h>

#include <memory>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_odometry
{

using namespace pcl_wgicp;
using CloudI = pcl::PointCloud<pcl::PointXYZI>;

namespace
{

/** Six frames of a static street along the built-in path, with exact poses. */
struct Drive {
  std::vector<CloudI::Ptr> scans;
  PoseVector truth; // T_0_i
};

const Drive&
drive()
{
  static const Drive d = [] {
    LidarSimulatorParameters p;
    p.lidar.azimuth_step_deg = 0.4;
    p.scene.dynamic_objects = false;
    p.seed = 5;
    const LidarSimulator sim(LidarSimulator::builtinPath(6), p);
    Drive out;
    const Eigen::Matrix4d first_inverse = sim.getPoses().front().inverse();
    for (std::size_t i = 0; i < sim.size(); ++i) {
      out.scans.push_back(sim.simulateFrame(i).cloud);
      out.truth.push_back(first_inverse * sim.getPoses()[i]);
    }
    return out;
  }();
  return d;
}

odometry::OdometryOptions
options()
{
  odometry::OdometryOptions o;
  o.voxel_size = 0.5;
  o.threads = 2;
  return o;
}

std::vector<odometry::FrameRecord>
run(const odometry::OdometryOptions& o)
{
  odometry::Odometry<pcl::PointXYZI> odo(o);
  for (const auto& scan : drive().scans)
    odo.addFrame(scan);
  return odo.getRecords();
}

PoseVector
posesOf(const std::vector<odometry::FrameRecord>& records)
{
  PoseVector poses;
  for (const auto& r : records)
    poses.push_back(r.pose);
  return poses;
}

} // namespace

TEST(Odometry, FollowsTheExactTruthAndRecordsEveryFrame)
{
  const auto records = run(options());
  ASSERT_EQ(records.size(), drive().scans.size());
  const RelativePoseErrors rpe
      = computeRelativePoseErrors(drive().truth, posesOf(records));
  for (std::size_t i = 0; i + 1 < records.size(); ++i) {
    EXPECT_LT(rpe.translation_m[i], 0.02) << "frame " << i + 1;
    EXPECT_LT(rpe.rotation_deg[i], 0.1) << "frame " << i + 1;
  }
  const PoseError end = computePoseError(drive().truth.back(), records.back().pose);
  EXPECT_LT(end.translation_m, 0.05);
  // The drive moves about a metre per frame: errors this small are not a standing
  // still.
  const Eigen::Vector3d travelled = drive().truth.back().topRightCorner<3, 1>();
  EXPECT_GT(travelled.norm(), 2.0);

  EXPECT_TRUE(records[0].pose.isIdentity());
  EXPECT_EQ(records[0].iterations, 0);
  for (std::size_t i = 0; i < records.size(); ++i) {
    const odometry::FrameRecord& r = records[i];
    EXPECT_EQ(r.index, i);
    EXPECT_GT(r.points, 1000u);
    EXPECT_LT(r.points, drive().scans[i]->size()); // downsampled
    EXPECT_GT(r.ms.downsample, 0.0);
    EXPECT_EQ(r.ms.network, 0.0); // no model
    if (i == 0)
      continue;
    EXPECT_TRUE(r.converged) << "frame " << i;
    EXPECT_GT(r.iterations, 0);
    EXPECT_GT(r.ms.registration, 0.0);
    EXPECT_TRUE(r.pose.isApprox(records[i - 1].pose * r.relative, 1e-12));
  }
}

TEST(Odometry, GuessesWithConstantVelocity)
{
  const auto records = run(options());
  ASSERT_GE(records.size(), 3u);
  EXPECT_TRUE(records[1].guess.isIdentity());
  for (std::size_t i = 2; i < records.size(); ++i)
    EXPECT_TRUE(records[i].guess == records[i - 1].relative) << "frame " << i;
  // The guess is close: the previous step is within 10 cm of the true step.
  const Eigen::Matrix4d step = drive().truth[2].inverse() * drive().truth[3];
  EXPECT_LT(computePoseError(step, records[3].guess).translation_m, 0.1);
}

TEST(Odometry, ReusingCovariancesGivesTheSamePosesAsRecomputing)
{
  const auto records = run(options());
  // Everything recomputed: a fresh registration per pair, covariances from scratch.
  std::vector<CloudI::Ptr> down;
  for (const auto& scan : drive().scans) {
    CloudI::Ptr d(new CloudI);
    pcl::VoxelGrid<pcl::PointXYZI> grid;
    grid.setLeafSize(0.5f, 0.5f, 0.5f);
    grid.setInputCloud(scan);
    grid.filter(*d);
    down.push_back(d);
  }
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity(),
                  velocity = Eigen::Matrix4d::Identity();
  for (std::size_t i = 1; i < down.size(); ++i) {
    WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZI, pcl::PointXYZI> reg;
    reg.setNumberOfThreads(2);
    reg.setMaxCorrespondenceDistance(1.5);
    reg.setInputSource(down[i]);
    reg.setInputTarget(down[i - 1]);
    CloudI aligned;
    reg.align(aligned, velocity.cast<float>());
    velocity = reg.getFinalTransformation().cast<double>();
    pose = pose * velocity;
    EXPECT_LT((pose - records[i].pose).cwiseAbs().maxCoeff(), 1e-9) << "frame " << i;
  }
}

TEST(Odometry, WeightsAndRejectionRun)
{
  odometry::OdometryOptions o = options();
  o.model = resolveModelPath("");
  o.rejection_ratio = 0.25;
  o.soft_correspondences = 3;
  const auto records = run(o);
  ASSERT_EQ(records.size(), drive().scans.size());
  const RelativePoseErrors rpe
      = computeRelativePoseErrors(drive().truth, posesOf(records));
  for (std::size_t i = 1; i < records.size(); ++i) {
    EXPECT_TRUE(records[i].converged) << "frame " << i;
    EXPECT_GT(records[i].ms.network, 0.0);
    EXPECT_LT(rpe.translation_m[i - 1], 0.05) << "frame " << i;
  }
  // The weighted run is a different run than the unweighted one.
  const auto plain = run(options());
  EXPECT_FALSE(plain.back().pose == records.back().pose);
}

TEST(Odometry, PreparedFramesWithTheCallersGuess)
{
  // The training data path: clouds downsampled by train::downsample, covariances and
  // weights from the caller, guesses from the truth.
  odometry::OdometryOptions o = options();
  o.voxel_size = 0.0;
  odometry::Odometry<pcl::PointXYZ, double> odo(o);
  for (std::size_t i = 0; i < drive().scans.size(); ++i) {
    odometry::PreparedFrame<pcl::PointXYZ> frame;
    frame.cloud = train::downsample(*drive().scans[i], 0.5);
    train::CloudFeatures features;
    std::string error;
    ASSERT_TRUE(train::computeCloudFeatures(*frame.cloud, 20, 1e-3, 2, features, error))
        << error;
    frame.covariances = features.covariances;
    frame.weights
        = std::make_shared<const std::vector<float>>(frame.cloud->size(), 1.0f);
    Eigen::Matrix4d guess = Eigen::Matrix4d::Identity();
    if (i >= 2)
      guess = drive().truth[i - 2].inverse() * drive().truth[i - 1];
    const odometry::FrameRecord& r = odo.addPreparedFrame(frame, guess);
    if (i > 0) {
      EXPECT_TRUE(r.guess == guess);
    }
    EXPECT_EQ(r.ms.downsample, 0.0);
  }
  const PoseError end = computePoseError(drive().truth.back(), odo.getPoses().back());
  EXPECT_LT(end.translation_m, 0.05);
  odo.reset();
  EXPECT_TRUE(odo.getRecords().empty());
}

TEST(Odometry, BadFramesAreClearErrors)
{
  odometry::Odometry<pcl::PointXYZI> odo(options());
  odo.addFrame(drive().scans[0]);
  EXPECT_THROW(odo.addFrame(CloudI::Ptr(new CloudI)), odometry::OdometryError);
  EXPECT_THROW(odo.addFrame(CloudI::Ptr()), odometry::OdometryError);
  CloudI::Ptr few(new CloudI);
  for (int i = 0; i < 10; ++i)
    few->push_back(pcl::PointXYZI(static_cast<float>(i), 0.0f, 0.0f, 0.5f));
  try {
    odo.addFrame(few);
    ADD_FAILURE() << "a 10-point frame was accepted";
  } catch (const odometry::OdometryError& e) {
    EXPECT_NE(std::string(e.what()).find("only 10 points"), std::string::npos)
        << e.what();
  }
  // Nothing was recorded for the refused frames; the next good frame still tracks.
  ASSERT_EQ(odo.getRecords().size(), 1u);
  const odometry::FrameRecord& r = odo.addFrame(drive().scans[1]);
  EXPECT_TRUE(r.pose.allFinite());
  EXPECT_LT(computePoseError(drive().truth[1], r.pose).translation_m, 0.02);

  odometry::OdometryOptions bad = options();
  bad.rejection_ratio = 1.0;
  EXPECT_THROW(odometry::Odometry<pcl::PointXYZI>{ bad }, odometry::OdometryError);
  bad = options();
  bad.method = odometry::RegistrationMethod::PCL_GICP;
  bad.model = "wgicp_default.wgnn";
  EXPECT_THROW(odometry::Odometry<pcl::PointXYZI>{ bad }, odometry::OdometryError);
}

TEST(Odometry, PclGicpBaselineFollowsTheTruth)
{
  odometry::OdometryOptions o = options();
  o.method = odometry::RegistrationMethod::PCL_GICP;
  const auto records = run(o);
  const PoseError end = computePoseError(drive().truth.back(), records.back().pose);
  EXPECT_LT(end.translation_m, 0.1);
  EXPECT_GT(records.back().iterations, 0);
}

TEST(Odometry, RecognisesARawSpinningSweep)
{
  // A simulated revolution is one; half of it, a sparse copy or a cloud seen from
  // elsewhere is not.
  const CloudI& scan = *drive().scans[0];
  ASSERT_GT(scan.size(), 20000u);
  EXPECT_TRUE(odometry::looksLikeSpinningSweep(scan));
  CloudI front, sparse, moved;
  for (std::size_t i = 0; i < scan.size(); ++i) {
    const pcl::PointXYZI& p = scan[i];
    if (p.x > 0.0f)
      front.push_back(p);
    if (i % 8 == 0)
      sparse.push_back(p);
    pcl::PointXYZI q = p;
    q.x += 200.0f; // the sensor is far outside the cloud
    moved.push_back(q);
  }
  EXPECT_FALSE(odometry::looksLikeSpinningSweep(front));
  EXPECT_FALSE(odometry::looksLikeSpinningSweep(sparse));
  EXPECT_FALSE(odometry::looksLikeSpinningSweep(moved));
  EXPECT_FALSE(odometry::looksLikeSpinningSweep(CloudI()));
}

TEST(Odometry, DeskewsByPerPointTimesWhenGiven)
{
  // Times equal to the azimuth's give the azimuth's poses; times of the wrong size are
  // refused.
  odometry::OdometryOptions o = options();
  o.deskew = true;
  odometry::Odometry<pcl::PointXYZI> by_azimuth(o), by_time(o);
  const core::SweepModel kitti;
  for (const auto& scan : drive().scans) {
    auto times = std::make_shared<std::vector<float>>();
    for (const auto& p : *scan)
      times->push_back(static_cast<float>(core::sweepTime(p.x, p.y, kitti)));
    by_azimuth.addFrame(scan);
    by_time.addFrame(scan, times);
  }
  for (std::size_t i = 0; i < drive().scans.size(); ++i)
    EXPECT_LT((by_azimuth.getPoses()[i].topRightCorner<3, 1>()
               - by_time.getPoses()[i].topRightCorner<3, 1>())
                  .norm(),
              2e-4)
        << i;
  odometry::Odometry<pcl::PointXYZI> bad(o);
  EXPECT_THROW(
      bad.addFrame(drive().scans[0], std::make_shared<std::vector<float>>(3, 0.f)),
      odometry::OdometryError);
}

TEST(Odometry, ASecondDeskewPassUsesTheFramesOwnMotion)
{
  // Raw sweeps of a drive that speeds up and turns. Deskewed, the odometry is as
  // accurate as on the same drive's instantaneous scans; a second pass with each
  // frame's own registered motion is at least as accurate as one with the previous
  // frame's.
  LidarSimulatorParameters p;
  p.lidar.azimuth_step_deg = 0.4;
  p.scene.dynamic_objects = false;
  p.seed = 9;
  PoseVector path;
  double x = 0.0, yaw = 0.0;
  for (int i = 0; i < 8; ++i) {
    const double speed = 6.0 + 1.5 * i; // m/s, accelerating
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>()
        = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T(0, 3) = x;
    T(1, 3) = 0.02 * x * x;
    path.push_back(T);
    x += 0.1 * speed;
    yaw += 0.004 * i;
  }
  auto meanRpe = [&](double sweep, bool deskew, int passes) {
    LidarSimulatorParameters q = p;
    q.sweep_period = sweep;
    const LidarSimulator sim(path, q);
    odometry::OdometryOptions o = options();
    o.deskew = deskew;
    o.deskew_passes = passes;
    odometry::Odometry<pcl::PointXYZI> odo(o);
    for (std::size_t i = 0; i < sim.size(); ++i)
      odo.addFrame(sim.simulateFrame(i).cloud);
    return summarizeErrors(
               computeRelativePoseErrors(sim.getPoses(), odo.getPoses()).translation_m)
        .mean;
  };
  const double instantaneous = meanRpe(0.0, false, 1);
  const double one = meanRpe(0.1, true, 1), two = meanRpe(0.1, true, 2);
  EXPECT_LT(one, 1.5 * instantaneous + 0.002) << instantaneous;
  EXPECT_LE(two, one + 1e-4);
  EXPECT_LT(two, 0.01) << "m";
  odometry::OdometryOptions bad = options();
  bad.deskew_passes = 3;
  EXPECT_THROW(odometry::Odometry<pcl::PointXYZI>{ bad }, odometry::OdometryError);
}

} // namespace test_odometry
