// End-to-end runs of examples/wgicp_weights on a tiny generated cloud. The program is
// found next to this test in the build tree (../examples/), or in
// $PCL_WGICP_EXAMPLES_DIR; tests skip when absent.
#include "example_runner.h"

#include <pcl_wgicp/point_types.h>

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <gtest/gtest.h>

#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_example_weights
{

namespace fs = std::filesystem;

namespace
{

const char* const kProgram = "wgicp_weights";

using pcl_wgicp_test::isOneLine;
using pcl_wgicp_test::ProgramRun;
using pcl_wgicp_test::runExample;

struct TempDir : pcl_wgicp_test::TempDir {
  TempDir() : pcl_wgicp_test::TempDir("pcl_wgicp_weights_") {}
};

/** A 20 x 20 grid on z = 0 (spacing 0.1 m; planar) and a vertical pole of 30 points
 * (linear). */
constexpr std::size_t kGridPoints = 400, kPolePoints = 30;

void
writeScene(const std::string& path)
{
  pcl::PointCloud<pcl::PointXYZI> cloud;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j) {
      pcl::PointXYZI p;
      p.x = 0.1f * i;
      p.y = 0.1f * j;
      p.z = 0.0f;
      p.intensity = 1.0f;
      cloud.push_back(p);
    }
  for (int i = 0; i < 30; ++i) {
    pcl::PointXYZI p;
    p.x = 5.0f;
    p.y = 5.0f;
    p.z = 1.0f + 0.05f * i;
    p.intensity = 2.0f;
    cloud.push_back(p);
  }
  ASSERT_EQ(pcl::io::savePCDFileBinary(path, cloud), 0);
}

std::uint32_t
readBE(const std::vector<unsigned char>& b, std::size_t at)
{
  return (std::uint32_t(b[at]) << 24) | (std::uint32_t(b[at + 1]) << 16)
         | (std::uint32_t(b[at + 2]) << 8) | std::uint32_t(b[at + 3]);
}

} // namespace

TEST(ExampleWeights, HelpAndOptionErrors)
{
  PCL_WGICP_REQUIRE_EXAMPLE(kProgram);
  const ProgramRun help = runExample(kProgram, { "-h" });
  EXPECT_EQ(help.status, 0);
  EXPECT_NE(help.output.find("Usage:"), std::string::npos);
  EXPECT_NE(help.output.find("-geometric"), std::string::npos);

  TempDir dir;
  writeScene(dir / "scene.pcd");
  for (const std::vector<std::string>& args :
       { std::vector<std::string>{ dir / "scene.pcd" },
         std::vector<std::string>{
             dir / "scene.pcd", "-geometric", "-model", dir / "m.wgnn" } }) {
    const ProgramRun run = runExample(kProgram, args);
    EXPECT_EQ(run.status, 1) << run.output;
    EXPECT_TRUE(isOneLine(run.output)) << run.output;
    EXPECT_NE(run.output.find("exactly one of -model"), std::string::npos)
        << run.output;
  }
  const ProgramRun bad_k
      = runExample(kProgram, { dir / "scene.pcd", "-geometric", "-k", "2" });
  EXPECT_EQ(bad_k.status, 1);
  EXPECT_TRUE(isOneLine(bad_k.output)) << bad_k.output;
}

TEST(ExampleWeights, GeometricWritesPcdAndPng)
{
  PCL_WGICP_REQUIRE_EXAMPLE(kProgram);
  TempDir dir;
  writeScene(dir / "scene.pcd");
  const ProgramRun run = runExample(kProgram,
                                    { dir / "scene.pcd",
                                      "-geometric",
                                      "-k",
                                      "9",
                                      "-threads",
                                      "2",
                                      "-out",
                                      dir / "w.pcd",
                                      "-png",
                                      dir / "w.png" });
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_NE(run.output.find("median"), std::string::npos) << run.output;
  EXPECT_NE(run.output.find("not learned"), std::string::npos) << run.output;

  // The PCD has a weight field, one point per input point, weights in [0, 1].
  pcl::PCLPointCloud2 blob;
  ASSERT_EQ(pcl::io::loadPCDFile(dir / "w.pcd", blob), 0);
  bool has_weight = false;
  for (const pcl::PCLPointField& f : blob.fields)
    has_weight = has_weight
                 || (f.name == "weight" && f.datatype == pcl::PCLPointField::FLOAT32);
  EXPECT_TRUE(has_weight);
  pcl::PointCloud<pcl_wgicp::PointXYZIW> weights;
  ASSERT_EQ(pcl::io::loadPCDFile(dir / "w.pcd", weights), 0);
  ASSERT_EQ(weights.size(), kGridPoints + kPolePoints);
  for (const pcl_wgicp::PointXYZIW& p : weights) {
    ASSERT_TRUE(std::isfinite(p.weight));
    EXPECT_GE(p.weight, 0.0f);
    EXPECT_LE(p.weight, 1.0f);
  }
  // Planarity: an inner grid point is planar, the pole is a line.
  EXPECT_GT(weights[10 * 20 + 10].weight, 0.7f);
  EXPECT_LT(weights[kGridPoints + kPolePoints / 2].weight, 0.1f);
  EXPECT_FLOAT_EQ(weights[kGridPoints].z, 1.0f);
  EXPECT_FLOAT_EQ(weights[kGridPoints].intensity, 2.0f);

  // The PNG: signature, then an IHDR chunk of 13 bytes: 900 wide, 400..1100 tall, 8-bit
  // RGB.
  std::ifstream in(dir / "w.png", std::ios::binary);
  const std::vector<unsigned char> png((std::istreambuf_iterator<char>(in)),
                                       std::istreambuf_iterator<char>());
  ASSERT_GE(png.size(), 33u);
  const std::vector<unsigned char> signature
      = { 0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n' };
  EXPECT_TRUE(std::equal(signature.begin(), signature.end(), png.begin()));
  EXPECT_EQ(readBE(png, 8), 13u);
  EXPECT_EQ(std::string(png.begin() + 12, png.begin() + 16), "IHDR");
  EXPECT_EQ(readBE(png, 16), 900u);
  EXPECT_GE(readBE(png, 20), 400u);
  EXPECT_LE(readBE(png, 20), 1100u);
  EXPECT_EQ(png[24], 8); // bit depth
  EXPECT_EQ(png[25], 2); // RGB
  // Points, axes, numbers and the colour bar: far more than a blank picture compresses
  // to (~4 kB).
  EXPECT_GT(png.size(), 20000u);
  EXPECT_EQ(std::string(png.end() - 8, png.end() - 4), "IEND");

  // -plot with .svg: the same picture as vector graphics.
  const ProgramRun svg = runExample(kProgram,
                                    { dir / "scene.pcd",
                                      "-geometric",
                                      "-k",
                                      "9",
                                      "-out",
                                      "",
                                      "-plot",
                                      dir / "w.svg" });
  ASSERT_EQ(svg.status, 0) << svg.output;
  std::ifstream svg_in(dir / "w.svg");
  const std::string text((std::istreambuf_iterator<char>(svg_in)),
                         std::istreambuf_iterator<char>());
  EXPECT_EQ(text.rfind("<?xml", 0), 0u);
  EXPECT_NE(text.find("width=\"900pt\" height=\""), std::string::npos);

  // An unknown picture format is a one-line error naming the file.
  const ProgramRun bad = runExample(kProgram,
                                    { dir / "scene.pcd",
                                      "-geometric",
                                      "-k",
                                      "9",
                                      "-out",
                                      "",
                                      "-plot",
                                      dir / "w.gif" });
  EXPECT_EQ(bad.status, 1);
  EXPECT_TRUE(isOneLine(bad.output)) << bad.output;
  EXPECT_NE(bad.output.find("w.gif"), std::string::npos) << bad.output;
}

TEST(ExampleWeights, MissingModelIsOneLineError)
{
  PCL_WGICP_REQUIRE_EXAMPLE(kProgram);
  TempDir dir;
  writeScene(dir / "scene.pcd");
  const ProgramRun run = runExample(kProgram,
                                    { dir / "scene.pcd",
                                      "-model",
                                      dir / "no_such_model.wgnn",
                                      "-out",
                                      dir / "w.pcd",
                                      "-png",
                                      dir / "w.png" });
  EXPECT_NE(run.status, 0);
  EXPECT_TRUE(isOneLine(run.output)) << run.output;
  EXPECT_EQ(run.output.rfind("wgicp_weights: ", 0), 0u) << run.output;
  EXPECT_NE(run.output.find("no_such_model.wgnn"), std::string::npos) << run.output;
  EXPECT_FALSE(fs::exists(dir / "w.pcd"));
  EXPECT_FALSE(fs::exists(dir / "w.png"));

  std::ofstream(dir / "garbage.wgnn") << "not a weight network\n";
  const ProgramRun bad = runExample(
      kProgram,
      { dir / "scene.pcd", "-model", dir / "garbage.wgnn", "-out", dir / "w.pcd" });
  EXPECT_NE(bad.status, 0);
  EXPECT_TRUE(isOneLine(bad.output)) << bad.output;
  EXPECT_NE(bad.output.find("garbage.wgnn"), std::string::npos) << bad.output;
  EXPECT_FALSE(fs::exists(dir / "w.pcd"));
}

TEST(ExampleWeights, CorruptInputIsOneLineError)
{
  PCL_WGICP_REQUIRE_EXAMPLE(kProgram);
  TempDir dir;
  std::ofstream(dir / "corrupt.pcd")
      << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4\ngarbage\n";
  std::ofstream(dir / "short.bin", std::ios::binary)
      << "0123456789"; // not a multiple of 16 bytes
  std::ofstream(dir / "cloud.xyz") << "1 2 3\n";
  for (const std::string name :
       { "corrupt.pcd", "short.bin", "cloud.xyz", "missing.pcd" }) {
    const ProgramRun run = runExample(
        kProgram,
        { dir / name, "-geometric", "-out", dir / "w.pcd", "-png", dir / "w.png" });
    EXPECT_NE(run.status, 0) << name;
    EXPECT_TRUE(isOneLine(run.output)) << name << ": " << run.output;
    EXPECT_NE(run.output.find(name), std::string::npos) << run.output;
    EXPECT_FALSE(fs::exists(dir / "w.pcd")) << name;
  }
}

} // namespace test_example_weights
