// TUM trajectory files: round trip, conventions, and one-line errors.
#include <pcl_wgicp/io/pose_formats.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

// This file's own namespace: the unity build compiles several test files together.
namespace test_pose_formats
{

namespace fs = std::filesystem;
using namespace pcl_wgicp::io;

namespace
{

fs::path
tempFile(const std::string& name)
{
  return fs::temp_directory_path()
         / ("pcl_wgicp_tum_"
            + std::string(
                ::testing::UnitTest::GetInstance()->current_test_info()->name())
            + "_" + name);
}

void
writeText(const fs::path& p, const std::string& text)
{
  std::ofstream(p) << text;
}

std::string
errorOf(const fs::path& p)
{
  try {
    loadTumPoses(p.string());
  } catch (const PoseFormatError& e) {
    return e.what();
  }
  return "";
}

} // namespace

TEST(PoseFormats, TumRoundTrip)
{
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Poses poses;
  for (int i = 0; i < 50; ++i) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng))
                                  .normalized()
                                  .toRotationMatrix();
    T.topRightCorner<3, 1>() << 100.0 * u(rng), 100.0 * u(rng), 5.0 * u(rng);
    poses.push_back(T);
  }
  const std::vector<double> stamps = uniformTimestamps(poses.size(), 0.1);
  EXPECT_DOUBLE_EQ(stamps[10], 1.0);
  const fs::path file = tempFile("round.tum");
  saveTumPoses(file.string(), poses, stamps);
  const StampedPoses read = loadTumPoses(file.string());
  ASSERT_EQ(read.poses.size(), poses.size());
  ASSERT_EQ(read.timestamps.size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_NEAR(read.timestamps[i], stamps[i], 1e-6);
    // 9 decimals: translation to 1e-9 m, rotation entries to about 1e-8.
    EXPECT_LT(
        (read.poses[i].topRightCorner<3, 1>() - poses[i].topRightCorner<3, 1>()).norm(),
        1e-8);
    EXPECT_LT((read.poses[i].topLeftCorner<3, 3>() - poses[i].topLeftCorner<3, 3>())
                  .cwiseAbs()
                  .maxCoeff(),
              5e-8);
    EXPECT_EQ(read.poses[i].row(3), Eigen::RowVector4d(0, 0, 0, 1));
  }
  fs::remove(file);
}

TEST(PoseFormats, TumConventions)
{
  // A 90° turn about z at (1, 2, 3): q = (0, 0, sin 45°, cos 45°), order x y z w.
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>()
      = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.topRightCorner<3, 1>() << 1.0, 2.0, 3.0;
  const fs::path file = tempFile("one.tum");
  saveTumPoses(file.string(), Poses{ T }, { 12.5 });
  std::ifstream in(file);
  std::string header, line;
  std::getline(in, header);
  std::getline(in, line);
  EXPECT_EQ(header, "# timestamp tx ty tz qx qy qz qw");
  std::istringstream fields(line);
  double v[8];
  for (double& x : v)
    ASSERT_TRUE(fields >> x);
  EXPECT_DOUBLE_EQ(v[0], 12.5);
  EXPECT_DOUBLE_EQ(v[1], 1.0);
  EXPECT_DOUBLE_EQ(v[3], 3.0);
  EXPECT_NEAR(v[4], 0.0, 1e-9);
  EXPECT_NEAR(v[5], 0.0, 1e-9);
  EXPECT_NEAR(v[6], std::sqrt(0.5), 1e-9);
  EXPECT_NEAR(v[7], std::sqrt(0.5), 1e-9);
  fs::remove(file);

  // Comments, blank lines and an unnormalised quaternion (w = 2) are accepted.
  writeText(file,
            "# evo file\n\n0 1 2 3 0 0 0 2\n  # indented comment\n1.5 0 0 0 0 0 1 0\n");
  const StampedPoses read = loadTumPoses(file.string());
  ASSERT_EQ(read.poses.size(), 2u);
  const Eigen::Matrix3d R0 = read.poses[0].topLeftCorner<3, 3>();
  EXPECT_TRUE(R0.isIdentity(1e-12));
  EXPECT_NEAR(read.poses[1](0, 0), -1.0, 1e-12); // 180° about z
  EXPECT_DOUBLE_EQ(read.timestamps[1], 1.5);
  fs::remove(file);
}

TEST(PoseFormats, ErrorsAreOneLineWithTheLineNumber)
{
  const fs::path file = tempFile("bad.tum");
  writeText(file, "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 1\n");
  std::string e = errorOf(file);
  EXPECT_NE(e.find(file.string() + ":2:"), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos);
  writeText(file, "0 0 0 0 0 0 0 1 9\n");
  EXPECT_NE(errorOf(file).find(":1:"), std::string::npos);
  writeText(file, "0 0 0 0 0 0 0 0\n");
  EXPECT_NE(errorOf(file).find("zero-length quaternion"), std::string::npos);
  writeText(file, "0 nan 0 0 0 0 0 1\n");
  EXPECT_NE(errorOf(file).find("not finite"), std::string::npos);
  writeText(file, "0 x 0 0 0 0 0 1\n");
  EXPECT_NE(errorOf(file).find(":1:"), std::string::npos);
  fs::remove(file);
  EXPECT_NE(errorOf(file).find("cannot open"), std::string::npos);

  Eigen::Matrix4d bad = Eigen::Matrix4d::Identity();
  bad(0, 3) = std::nan("");
  EXPECT_THROW(saveTumPoses(file.string(), Poses{ bad }, { 0.0 }), PoseFormatError);
  EXPECT_THROW(saveTumPoses(file.string(), Poses{ Eigen::Matrix4d::Identity() }, {}),
               PoseFormatError);
  EXPECT_THROW(saveTumPoses("/no/such/folder/x.tum", Poses{}, {}), PoseFormatError);
  fs::remove(file);
}

TEST(PoseFormats, SequenceTimestamps)
{
  const fs::path dir = tempFile("seq");
  fs::remove_all(dir);
  fs::create_directories(dir / "velodyne");
  // No times.txt: 10 Hz.
  const std::vector<double> uniform
      = sequenceTimestamps((dir / "velodyne").string(), 3);
  ASSERT_EQ(uniform.size(), 3u);
  EXPECT_DOUBLE_EQ(uniform[2], 0.2);
  // KITTI layout: times.txt beside velodyne/ (scientific notation as KITTI writes it).
  writeText(dir / "times.txt",
            "0.000000e+00\n1.036224e-01\n2.072648e-01\n3.108850e-01\n");
  const std::vector<double> kitti = sequenceTimestamps((dir / "velodyne").string(), 3);
  ASSERT_EQ(kitti.size(), 3u);
  EXPECT_DOUBLE_EQ(kitti[1], 0.1036224);
  // Too short for the frames: uniform again.
  EXPECT_DOUBLE_EQ(sequenceTimestamps(dir.string(), 6)[5], 0.5);
  fs::remove_all(dir);
}

} // namespace test_pose_formats
