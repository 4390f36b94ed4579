// End-to-end runs of the example programs on tiny generated data. The programs are
// found next to this test in the build tree (../examples/), or in
// $PCL_WGICP_EXAMPLES_DIR; tests skip when absent.
#include "example_runner.h"
#include "test_data.h"

#include <pcl_wgicp/io/sequence.h>

#include <gtest/gtest.h>

#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_examples
{

namespace fs = std::filesystem;

namespace
{

using pcl_wgicp_test::lastLine;
using pcl_wgicp_test::ProgramRun;
using pcl_wgicp_test::readLines;
using pcl_wgicp_test::runExample;
using pcl_wgicp_test::TempDir;

} // namespace

TEST(Examples, SimulateHelpAndBadInput)
{
  PCL_WGICP_REQUIRE_EXAMPLE("wgicp_simulate");
  const ProgramRun help = runExample("wgicp_simulate", { "-h" });
  EXPECT_EQ(help.status, 0);
  EXPECT_NE(help.output.find("Usage:"), std::string::npos);
  const ProgramRun no_out = runExample("wgicp_simulate", { "-frames", "3" });
  EXPECT_EQ(no_out.status, 1);
  EXPECT_EQ(lastLine(no_out.output),
            "wgicp_simulate: -out <folder> is required (see -h)");
  TempDir dir;
  const ProgramRun zero
      = runExample("wgicp_simulate", { "-out", dir / "x", "-frames", "0" });
  EXPECT_EQ(zero.status, 1);
  EXPECT_NE(zero.output.find("-frames must be at least 1"), std::string::npos);
  std::ofstream(dir / "bad_poses.txt") << "1 0 0 0 0 1 0 0 0 0 1\n";
  const ProgramRun bad = runExample(
      "wgicp_simulate", { "-out", dir / "x", "-trajectory", dir / "bad_poses.txt" });
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(
      lastLine(bad.output).find("bad_poses.txt: line 1: expected 12 numbers, found 11"),
      std::string::npos)
      << bad.output;
}

TEST(Examples, SimulateThenOdometry)
{
  PCL_WGICP_REQUIRE_EXAMPLE("wgicp_simulate");
  PCL_WGICP_REQUIRE_EXAMPLE("wgicp_odometry");
  TempDir dir;
  const ProgramRun sim = runExample("wgicp_simulate",
                                    { "-out",
                                      dir / "seq",
                                      "-frames",
                                      "5",
                                      "-azimuth_step",
                                      "0.4",
                                      "-seed",
                                      "4",
                                      "-static" });
  ASSERT_EQ(sim.status, 0) << sim.output;
  EXPECT_EQ(readLines(dir / "seq/poses.txt").size(), 5u);
  EXPECT_TRUE(fs::exists(dir / "seq/velodyne/000004.bin"));
  EXPECT_EQ(fs::file_size(dir / "seq/labels/000004.label") * 16,
            fs::file_size(dir / "seq/velodyne/000004.bin"));

  const ProgramRun odo = runExample(
      "wgicp_odometry",
      { dir / "seq", "-voxel", "0.5", "-threads", "2", "-out", dir / "run" });
  ASSERT_EQ(odo.status, 0) << odo.output;
  EXPECT_NE(odo.output.find("reference poses: " + (dir / "seq") + "/poses.txt"),
            std::string::npos);
  // The simulator writes raw (motion-distorted) sweeps; the odometry sees it and
  // deskews.
  EXPECT_NE(odo.output.find("scans: deskewed by azimuth"), std::string::npos)
      << odo.output;
  EXPECT_NE(odo.output.find("(auto: raw spinning-lidar sweeps"), std::string::npos);
  const auto poses = pcl_wgicp::loadKittiPoses(dir / "run/wgicp_poses.txt");
  const auto truth = pcl_wgicp::loadKittiPoses(dir / "seq/poses.txt");
  ASSERT_EQ(poses.size(), 5u);
  // Exact-GT simulated frames, static scene: odometry within 5 cm of the truth after 4
  // steps.
  EXPECT_LT((poses[4].topRightCorner<3, 1>() - truth[4].topRightCorner<3, 1>()).norm(),
            0.05);
  const auto csv = readLines(dir / "run/wgicp_frames.csv");
  ASSERT_EQ(csv.size(), 6u);
  EXPECT_EQ(csv[0].rfind("frame,file,tx", 0), 0u);
  std::ifstream png(dir / "run/trajectory.png", std::ios::binary);
  std::string signature(8, '\0');
  png.read(&signature[0], 8);
  EXPECT_EQ(signature, std::string("\x89PNG\r\n\x1a\n", 8));
}

TEST(Examples, OdometryBadInput)
{
  PCL_WGICP_REQUIRE_EXAMPLE("wgicp_odometry");
  TempDir dir;
  const ProgramRun missing = runExample("wgicp_odometry", { dir / "nothing" });
  EXPECT_EQ(missing.status, 1);
  EXPECT_NE(lastLine(missing.output).find("is not a folder"), std::string::npos)
      << missing.output;
  fs::create_directories(dir / "seq");
  std::ofstream(dir / "seq/000000.bin", std::ios::binary) << "0123456789"; // 10 bytes
  std::ofstream(dir / "seq/000001.bin", std::ios::binary) << "0123456789";
  const ProgramRun corrupt = runExample("wgicp_odometry", { dir / "seq" });
  EXPECT_EQ(corrupt.status, 1);
  EXPECT_NE(lastLine(corrupt.output).find("not a multiple of 16"), std::string::npos)
      << corrupt.output;
  const ProgramRun rejection
      = runExample("wgicp_odometry", { dir / "seq", "-rejection", "0.3" });
  EXPECT_EQ(rejection.status, 1);
  EXPECT_NE(rejection.output.find("-rejection needs -model"), std::string::npos);
}

TEST(Examples, AlignRealOutdoorPair)
{
  PCL_WGICP_REQUIRE_EXAMPLE("wgicp_align");
  PCL_WGICP_REQUIRE_DATA("outdoor_pair/source.ply");
  TempDir dir;
  const ProgramRun run
      = runExample("wgicp_align",
                   { pcl_wgicp_test::dataPath("outdoor_pair/source.ply"),
                     pcl_wgicp_test::dataPath("outdoor_pair/target.ply"),
                     "-voxel",
                     "0.05",
                     "-threads",
                     "2",
                     "-reference",
                     pcl_wgicp_test::dataPath("outdoor_pair/T_target_source.txt"),
                     "-out",
                     dir / "aligned.pcd" });
  ASSERT_EQ(run.status, 0) << run.output;
  const std::size_t at = run.output.find("error vs ");
  ASSERT_NE(at, std::string::npos) << run.output;
  double metres = 0.0, degrees = 0.0;
  ASSERT_EQ(std::sscanf(run.output.c_str() + run.output.find(": ", at) + 2,
                        "%lf m, %lf deg",
                        &metres,
                        &degrees),
            2);
  // The two published references differ by 1.9 cm / 0.23°, so either is right to about
  // that.
  EXPECT_LT(metres, 0.03);
  EXPECT_LT(degrees, 0.35);
  EXPECT_EQ(pcl_wgicp::loadPcd(dir / "aligned.pcd")->size(), 69792u);
}

} // namespace test_examples
