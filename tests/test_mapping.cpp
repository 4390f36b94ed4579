// Mapping on a simulated loop with exact poses: scan-to-map odometry and its keyframes,
// deskewed scan-to-map odometry on the real drive against its reference poses,
// loop verification (a true revisit accepted with the right pose, wrong places
// refused), the whole mapper closing the loop, the global map, and wgicp_mapping end to
// end.
#include "example_runner.h"
#include "test_data.h"

#include <pcl_wgicp/common/voxel_downsample.h>
#include <pcl_wgicp/eval/odometry_metrics.h>
#include <pcl_wgicp/io/sequence.h>
#include <pcl_wgicp/mapping/mapper.h>
#include <pcl_wgicp/sim/lidar_simulator.h>

#include <pcl/common/transforms.h>
#include <pcl/io/pcd_io.h>

#include <Eigen/Eigenvalues>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <string>
#include <tuple>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_mapping
{

using namespace pcl_wgicp;
using CloudI = pcl::PointCloud<pcl::PointXYZI>;

namespace
{

constexpr double kRadius = 30.0; // metres
constexpr double kStep = 2.0;    // metres per frame
constexpr std::size_t kFrames = 120;
// One lap is 2 pi 30 / 2 = 94.2 frames: frames 95-119 drive over frames 1-25 again.
constexpr double kLapFrames = 2.0 * M_PI * kRadius / kStep;

/** The ego path: counter-clockwise around the circle, starting at the origin heading
 * +x.
 */
PoseVector
circlePath(std::size_t n)
{
  return LidarSimulator::circlePath(n, kRadius, kStep);
}

struct Loop {
  std::vector<CloudI::Ptr> scans;
  PoseVector truth; // T_0_i
};

/** 120 frames of a street laid along the circle (moving cars and pedestrians, so the
 * second lap does not see the same objects in the same places). */
const Loop&
loop()
{
  static const Loop l = [] {
    LidarSimulatorParameters p;
    p.lidar.azimuth_step_deg = 1.0;
    p.seed = 11;
    const LidarSimulator sim(circlePath(kFrames), p);
    Loop out;
    const Eigen::Matrix4d first_inverse = sim.getPoses().front().inverse();
    for (std::size_t i = 0; i < sim.size(); ++i) {
      out.scans.push_back(sim.simulateFrame(i).cloud);
      out.truth.push_back(first_inverse * sim.getPoses()[i]);
    }
    return out;
  }();
  return l;
}

CloudI::Ptr
downsampled(std::size_t i)
{
  return common::voxelDownsample<pcl::PointXYZI>(loop().scans[i], 0.5);
}

/** Frames c-3 … c+3 in frame c's coordinates (exact poses), voxelised. */
CloudI::Ptr
submapAround(std::size_t c)
{
  CloudI::Ptr map(new CloudI);
  CloudI moved;
  const Eigen::Matrix4d to_c = loop().truth[c].inverse();
  for (std::size_t j = c - 3; j <= c + 3; ++j) {
    pcl::transformPointCloud(
        *downsampled(j), moved, Eigen::Matrix4d(to_c * loop().truth[j]).cast<float>());
    *map += moved;
  }
  return common::voxelDownsample<pcl::PointXYZI>(map, 0.5);
}

double
translationError(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b)
{
  return (a.inverse() * b).topRightCorner<3, 1>().norm();
}

double
rotationErrorDeg(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b)
{
  const Eigen::Matrix3d R = (a.inverse() * b).topLeftCorner<3, 3>();
  return std::acos(std::min(1.0, std::max(-1.0, 0.5 * (R.trace() - 1.0)))) * 180.0
         / M_PI;
}

Eigen::Matrix4d
perturbed(const Eigen::Matrix4d& T, double dx, double dy, double yaw_deg)
{
  Eigen::Matrix4d D = Eigen::Matrix4d::Identity();
  D.topLeftCorner<3, 3>()
      = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ())
            .toRotationMatrix();
  D(0, 3) = dx;
  D(1, 3) = dy;
  return D * T;
}

} // namespace

TEST(ScanToMapOdometry, FollowsTheLoopAndSelectsKeyframesByDistance)
{
  odometry::OdometryOptions o;
  o.voxel_size = 0.5;
  o.threads = 2;
  o.local_map_keyframes = 8;
  o.keyframe_distance = 5.0; // 2 m per frame: frames 0, 3, 6, ... become keyframes
  odometry::Odometry<pcl::PointXYZI> odometry(o);
  for (std::size_t i = 0; i < 60; ++i)
    odometry.addFrame(loop().scans[i]);
  const auto& records = odometry.getRecords();
  for (std::size_t i = 0; i < records.size(); ++i) {
    EXPECT_EQ(records[i].keyframe, i % 3 == 0) << "frame " << i;
    EXPECT_TRUE(records[i].converged) << "frame " << i;
  }
  PoseVector truth(loop().truth.begin(), loop().truth.begin() + 60);
  const auto rpe = computeRelativePoseErrors(truth, odometry.getPoses());
  const ErrorSummary st = summarizeErrors(rpe.translation_m);
  EXPECT_LT(st.mean, 0.03);
  EXPECT_LT(translationError(truth.back(), odometry.getPoses().back()), 0.6);
  // The Hessian is for a perturbation of T_0_i: finite and positive definite.
  const Eigen::SelfAdjointEigenSolver<core::Matrix6d> eig(records.back().hessian);
  EXPECT_GT(eig.eigenvalues()(0), 0.0);

  // The last frame is the one that was registered, downsampled.
  EXPECT_EQ(odometry.getLastFrame().cloud->size(), records.back().points);
}

// Scan-to-map with learned weights and half the points rejected (in the scan and in the
// local map, which carries the keyframes' mean weights per voxel) still follows the
// loop.
TEST(ScanToMapOdometry, WeightedWithRejectionFollowsTheLoop)
{
  odometry::OdometryOptions o;
  o.threads = 2;
  o.local_map_keyframes = 8;
  o.model = "wgicp_default.wgnn";
  o.rejection_ratio = 0.5;
  odometry::Odometry<pcl::PointXYZI> odometry(o);
  for (std::size_t i = 0; i < 40; ++i)
    odometry.addFrame(loop().scans[i]);
  ASSERT_TRUE(odometry.getLastFrame().weights);
  PoseVector truth(loop().truth.begin(), loop().truth.begin() + 40);
  const auto rpe = computeRelativePoseErrors(truth, odometry.getPoses());
  EXPECT_LT(summarizeErrors(rpe.translation_m).mean, 0.03);
  EXPECT_LT(translationError(truth.back(), odometry.getPoses().back()), 0.4);
  for (const auto& r : odometry.getRecords())
    EXPECT_TRUE(r.converged) << "frame " << r.index;
}

// pcl::GICP against the same local map (the baseline of scan-to-map).
TEST(ScanToMapOdometry, RunsWithPclGicpToo)
{
  odometry::OdometryOptions o;
  o.method = odometry::RegistrationMethod::PCL_GICP;
  o.local_map_keyframes = 5;
  odometry::Odometry<pcl::PointXYZI> odometry(o);
  for (std::size_t i = 0; i < 12; ++i)
    odometry.addFrame(loop().scans[i]);
  PoseVector truth(loop().truth.begin(), loop().truth.begin() + 12);
  const auto rpe = computeRelativePoseErrors(truth, odometry.getPoses());
  EXPECT_LT(summarizeErrors(rpe.translation_m).mean, 0.05);
  for (const auto& r : odometry.getRecords())
    EXPECT_TRUE(r.keyframe); // 2 m per frame
}

TEST(ScanToMapOdometry, RefusesBadOptions)
{
  odometry::OdometryOptions o;
  o.local_map_keyframes = -1;
  EXPECT_THROW(odometry::Odometry<pcl::PointXYZI>{ o }, odometry::OdometryError);
  o.local_map_keyframes = 5;
  o.keyframe_distance = std::nan("");
  EXPECT_THROW(odometry::Odometry<pcl::PointXYZI>{ o }, odometry::OdometryError);
}

// The real drive (raw HDL-64E scans, every second frame: 0.2 s apart): deskewing cuts
// the drift of frame-to-frame and scan-to-map odometry, and scan-to-map on deskewed
// scans drifts less than frame-to-frame on raw scans (figures in docs/MAPPING.md).
TEST(ScanToMapOdometry, DeskewedDriftsLessOnTheRealDrive)
{
  PCL_WGICP_REQUIRE_DATA("kitti_raw_0005_even/poses_reference.txt");
  const io::LidarSequence sequence(pcl_wgicp_test::dataPath("kitti_raw_0005_even"));
  PoseVector reference = loadKittiPoses(
      pcl_wgicp_test::dataPath("kitti_raw_0005_even/poses_reference.txt"));
  std::vector<CloudI::Ptr> scans;
  for (std::size_t i = 0; i < sequence.size(); ++i)
    scans.push_back(sequence.load(i));
  reference.resize(scans.size());
  auto drift = [&](int keyframes, bool deskew) {
    odometry::OdometryOptions o;
    o.threads = 2;
    o.local_map_keyframes = keyframes;
    o.deskew = deskew;
    o.frame_period = 0.2;
    odometry::Odometry<pcl::PointXYZI> odometry(o);
    for (const auto& scan : scans)
      odometry.addFrame(scan);
    EXPECT_EQ(odometry.getRecords().size(), scans.size());
    return computeSegmentDrift(reference, odometry.getPoses(), shortSegmentLengths())
        .translation_percent;
  };
  const double f2f_raw = drift(0, false), f2f_deskewed = drift(0, true);
  const double s2m_raw = drift(10, false), s2m_deskewed = drift(10, true);
  std::printf("t_rel 5-50 m: frame-to-frame %.3f %% raw, %.3f %% deskewed; scan-to-map "
              "%.3f %% raw, %.3f %% deskewed\n",
              f2f_raw,
              f2f_deskewed,
              s2m_raw,
              s2m_deskewed);
  EXPECT_LT(f2f_deskewed, 0.75 * f2f_raw);
  EXPECT_LT(s2m_deskewed, 0.5 * s2m_raw);
  EXPECT_LT(s2m_deskewed, 0.4 * f2f_raw);
}

TEST(LoopVerifier, AcceptsTheRevisitWithTheRightPose)
{
  // Frame 100 is 0.24 frames (0.5 m) past frame 6 on its second lap.
  const std::size_t q = 100, c = 6;
  const Eigen::Matrix4d truth = loop().truth[c].inverse() * loop().truth[q];
  mapping::LoopClosureOptions options;
  mapping::LoopVerifier verifier(options, 2);
  // A current estimate that drifted by 1.6 m and 8 degrees, and a descriptor-like
  // guess (yaw only, 5 degrees off).
  mapping::LoopVerifier::Guesses guesses;
  guesses.push_back(perturbed(truth, 1.2, -1.0, 8.0));
  Eigen::Matrix4d yaw_only = perturbed(Eigen::Matrix4d::Identity(), 0.0, 0.0, 5.0);
  yaw_only.topLeftCorner<3, 3>()
      = yaw_only.topLeftCorner<3, 3>() * truth.topLeftCorner<3, 3>();
  guesses.push_back(yaw_only);
  const mapping::LoopRecord r
      = verifier.verify(downsampled(q), submapAround(c), guesses, 190.0);
  EXPECT_TRUE(r.accepted) << r.reason << " overlap " << r.overlap << " information "
                          << r.translation_information << " correction "
                          << r.correction;
  EXPECT_LT(translationError(truth, r.relative), 0.05);
  EXPECT_LT(rotationErrorDeg(truth, r.relative), 0.3);
  EXPECT_GT(r.overlap, 0.8);
  EXPECT_NEAR(r.correction, std::hypot(1.2, 1.0), 0.6);
  EXPECT_NEAR(r.allowed_correction, 3.0 + 0.05 * 190.0, 1e-9);
  // The loop edge's information: positive definite.
  const Eigen::SelfAdjointEigenSolver<core::Matrix6d> eig(verifier.getHessian());
  EXPECT_GT(eig.eigenvalues()(0), 0.0);

  // Each guess alone also finds it.
  for (const Eigen::Matrix4d& g : guesses) {
    const auto single = verifier.verify(
        downsampled(q), submapAround(c), mapping::LoopVerifier::Guesses{ g }, 190.0);
    EXPECT_TRUE(single.accepted) << single.reason;
    EXPECT_LT(translationError(truth, single.relative), 0.05);
  }
}

TEST(LoopVerifier, RefusesWrongPlaces)
{
  mapping::LoopClosureOptions options;
  mapping::LoopVerifier verifier(options, 2);
  const std::size_t q = 100;
  // (1) The other side of the circle, claimed to be the same place.
  // (2) 16 m further along the same street, claimed to be the same place.
  for (std::size_t c : { 50u, 14u }) {
    const auto r = verifier.verify(
        downsampled(q), submapAround(c), { Eigen::Matrix4d::Identity() }, 190.0);
    EXPECT_FALSE(r.accepted) << "candidate " << c << ": overlap " << r.overlap;
  }
  // (3) The right place, but the registration's answer is further from the estimate
  // than odometry can drift over 10 m of path.
  const std::size_t c = 6;
  const Eigen::Matrix4d truth = loop().truth[c].inverse() * loop().truth[q];
  const auto far = verifier.verify(
      downsampled(q), submapAround(c), { perturbed(truth, 3.0, 2.5, 0.0) }, 10.0);
  EXPECT_FALSE(far.accepted);
  EXPECT_EQ(far.reason, "correction larger than the odometry can drift");
  EXPECT_THROW(verifier.verify(downsampled(q), submapAround(c), {}, 1.0),
               std::invalid_argument);
}

TEST(Mapper, ClosesTheSimulatedLoop)
{
  mapping::MappingOptions options;
  options.odometry.threads = 2;
  mapping::Mapper mapper(options);
  for (const auto& scan : loop().scans)
    mapper.addFrame(scan);
  mapper.optimize();
  ASSERT_EQ(mapper.size(), kFrames);
  EXPECT_EQ(mapper.numKeyframes(), kFrames); // 2 m per frame: every frame
  ASSERT_GE(mapper.numAcceptedLoops(), 10u);
  // No false loop: every accepted edge matches the truth, and joins frames about one
  // lap apart.
  for (const auto& l : mapper.getLoops()) {
    if (!l.accepted)
      continue;
    const Eigen::Matrix4d truth
        = loop().truth[l.match].inverse() * loop().truth[l.query];
    EXPECT_LT(translationError(truth, l.relative), 0.1) << l.query << " -> " << l.match;
    EXPECT_NEAR(static_cast<double>(l.query - l.match), kLapFrames, 3.0);
  }
  const PoseVector before = mapper.getOdometryPoses();
  const PoseVector after = mapper.getPoses();
  const double ate_before = computeAbsoluteTrajectoryError(loop().truth, before);
  const double ate_after = computeAbsoluteTrajectoryError(loop().truth, after);
  std::printf("ATE before %.3f m, after %.3f m; end error before %.3f, after %.3f m\n",
              ate_before,
              ate_after,
              translationError(loop().truth.back(), before.back()),
              translationError(loop().truth.back(), after.back()));
  EXPECT_LT(ate_after, ate_before);
  EXPECT_LT(translationError(loop().truth.back(), after.back()), 0.15);
  // Local accuracy kept.
  const auto rpe_after
      = summarizeErrors(computeRelativePoseErrors(loop().truth, after).translation_m);
  const auto rpe_before
      = summarizeErrors(computeRelativePoseErrors(loop().truth, before).translation_m);
  EXPECT_LT(rpe_after.mean, rpe_before.mean + 0.005);

  // The global map: one point per voxel, weight 1 without a model.
  const auto map = mapper.buildMap(0.5);
  ASSERT_GT(map->size(), 1000u);
  std::set<std::tuple<long, long, long>> cells;
  for (const auto& p : *map) {
    EXPECT_FLOAT_EQ(p.weight, 1.0f);
    cells.emplace(std::lround(std::floor(p.x / 0.5)),
                  std::lround(std::floor(p.y / 0.5)),
                  std::lround(std::floor(p.z / 0.5)));
  }
  // A centroid lies in its voxel; float rounding may put one on a neighbour's face.
  EXPECT_GE(static_cast<double>(cells.size()),
            0.9999 * static_cast<double>(map->size()));
  EXPECT_LE(cells.size(), map->size());
  EXPECT_FALSE(mapper.hasWeights());
  EXPECT_THROW(mapper.buildMap(0.0), std::invalid_argument);
}

TEST(Mapper, WithoutLoopsIsTheOdometry)
{
  mapping::MappingOptions options;
  options.odometry.threads = 2;
  options.loops.enabled = false;
  mapping::Mapper mapper(options);
  for (std::size_t i = 0; i < 30; ++i)
    mapper.addFrame(loop().scans[i]);
  mapper.optimize();
  EXPECT_EQ(mapper.numAcceptedLoops(), 0u);
  EXPECT_TRUE(mapper.getLoops().empty());
  const PoseVector before = mapper.getOdometryPoses(), after = mapper.getPoses();
  ASSERT_EQ(before.size(), after.size());
  for (std::size_t i = 0; i < before.size(); ++i)
    EXPECT_EQ(before[i], after[i]);
  options.information_scale = 0.0;
  EXPECT_THROW(mapping::Mapper{ options }, std::invalid_argument);
}

// ---- the program

TEST(Examples, MappingOnASimulatedLoop)
{
  PCL_WGICP_REQUIRE_EXAMPLE("wgicp_simulate");
  PCL_WGICP_REQUIRE_EXAMPLE("wgicp_mapping");
  const pcl_wgicp_test::TempDir dir;
  const std::string trajectory = (dir / "circle.txt");
  saveKittiPoses(trajectory, circlePath(kFrames));
  const auto sim = pcl_wgicp_test::runExample("wgicp_simulate",
                                              { "-out",
                                                (dir / "seq"),
                                                "-frames",
                                                std::to_string(kFrames),
                                                "-trajectory",
                                                trajectory,
                                                "-lidar_frame",
                                                "-azimuth_step",
                                                "1",
                                                "-seed",
                                                "3" });
  ASSERT_EQ(sim.status, 0) << sim.output;
  const std::string out = (dir / "run");
  const auto run = pcl_wgicp_test::runExample(
      "wgicp_mapping", { (dir / "seq"), "-out", out, "-threads", "2" });
  ASSERT_EQ(run.status, 0) << run.output;
  for (const char* f : { "poses.txt",
                         "poses.tum",
                         "odometry_poses.txt",
                         "loops.csv",
                         "map.pcd",
                         "map.png",
                         "report.txt" })
    EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(out) / f)) << f;
  EXPECT_NE(run.output.find("reference poses: "), std::string::npos);
  EXPECT_NE(run.output.find("after loop closure"), std::string::npos) << run.output;
  const PoseVector truth = loadKittiPoses((dir / "seq/poses.txt"));
  const PoseVector after = loadKittiPoses(out + "/poses.txt");
  const PoseVector before = loadKittiPoses(out + "/odometry_poses.txt");
  ASSERT_EQ(after.size(), kFrames);
  EXPECT_LT(computeAbsoluteTrajectoryError(truth, after),
            computeAbsoluteTrajectoryError(truth, before));
  pcl::PointCloud<pcl::PointXYZI> map;
  ASSERT_EQ(pcl::io::loadPCDFile(out + "/map.pcd", map), 0);
  EXPECT_GT(map.size(), 1000u);

  // Bad input: one line, exit 1.
  const auto no_out = pcl_wgicp_test::runExample("wgicp_mapping", { (dir / "seq") });
  EXPECT_EQ(no_out.status, 1);
  EXPECT_EQ(no_out.output, "wgicp_mapping: give an output folder with -out\n");
  const auto bad = pcl_wgicp_test::runExample(
      "wgicp_mapping", { (dir / "seq"), "-out", out, "-loop_overlap", "lots" });
  EXPECT_EQ(bad.status, 1);
  EXPECT_EQ(bad.output, "wgicp_mapping: -loop_overlap 'lots' is not a number\n");
  const auto missing
      = pcl_wgicp_test::runExample("wgicp_mapping", { (dir / "nothing"), "-out", out });
  EXPECT_EQ(missing.status, 1);
  EXPECT_EQ(std::count(missing.output.begin(), missing.output.end(), '\n'), 1)
      << missing.output;
}

} // namespace test_mapping
