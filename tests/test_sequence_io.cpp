// Tests for pcl_wgicp/io/sequence.h: KITTI .bin, PCD folders, KITTI pose and
// calibration files.
#include "test_data.h"

#include <pcl_wgicp/io/sequence.h>

#include <pcl/io/pcd_io.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <unistd.h>

// This file's own namespace: the unity build compiles several test files together.
namespace test_sequence_io
{

namespace fs = std::filesystem;
using pcl_wgicp::SequenceError;

namespace
{

/** A fresh temporary folder per test, removed afterwards. */
class TempDir
{
public:
  TempDir()
  {
    const testing::TestInfo* info
        = testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path()
            / ("pcl_wgicp_" + std::string(info->name()) + "_"
               + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir()
  {
    fs::remove_all(path_);
  }
  std::string file(const std::string& name) const
  {
    return (path_ / name).string();
  }
  const fs::path& path() const
  {
    return path_;
  }

private:
  fs::path path_;
};

void
writeText(const std::string& path, const std::string& text)
{
  std::ofstream out(path, std::ios::binary);
  out << text;
}

void
writeBytes(const std::string& path, const std::string& bytes)
{
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::string
readBytes(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

pcl::PointCloud<pcl::PointXYZI>
makeCloud(std::size_t n)
{
  pcl::PointCloud<pcl::PointXYZI> cloud;
  for (std::size_t i = 0; i < n; ++i) {
    pcl::PointXYZI p;
    p.x = 0.5f * static_cast<float>(i) - 3.25f;
    p.y = std::sin(static_cast<float>(i));
    p.z = -1.0f / static_cast<float>(i + 1);
    p.intensity = static_cast<float>(i % 7) / 7.0f;
    cloud.push_back(p);
  }
  return cloud;
}

/** Expect a SequenceError whose message is one line that contains every given piece. */
template <typename F>
void
expectSequenceError(F&& f, const std::vector<std::string>& pieces)
{
  try {
    f();
    ADD_FAILURE() << "no SequenceError thrown";
  } catch (const SequenceError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.find('\n'), std::string::npos)
        << "message is not one line: " << what;
    for (const std::string& piece : pieces)
      EXPECT_NE(what.find(piece), std::string::npos)
          << "'" << piece << "' missing in: " << what;
  }
}

Eigen::Matrix4d
somePose(double angle, double tx)
{
  Eigen::Affine3d T
      = Eigen::Translation3d(tx, -2.0 * tx, 0.25)
        * Eigen::AngleAxisd(angle, Eigen::Vector3d(0.2, -0.3, 1.0).normalized());
  return T.matrix();
}

} // namespace

// ---- KITTI .bin
// ------------------------------------------------------------------------------

TEST(Sequence, KittiBinRoundTripIsBitExact)
{
  TempDir dir;
  const pcl::PointCloud<pcl::PointXYZI> cloud = makeCloud(101);
  pcl_wgicp::saveKittiBin(dir.file("a.bin"), cloud);
  EXPECT_EQ(fs::file_size(dir.file("a.bin")), 101u * 16u);
  const auto loaded = pcl_wgicp::loadKittiBin(dir.file("a.bin"));
  ASSERT_EQ(loaded->size(), cloud.size());
  EXPECT_TRUE(loaded->is_dense);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_EQ((*loaded)[i].x, cloud[i].x);
    EXPECT_EQ((*loaded)[i].y, cloud[i].y);
    EXPECT_EQ((*loaded)[i].z, cloud[i].z);
    EXPECT_EQ((*loaded)[i].intensity, cloud[i].intensity);
  }
}

TEST(Sequence, KittiBinWrongSizeNamesFileAndOffset)
{
  TempDir dir;
  pcl_wgicp::saveKittiBin(dir.file("bad.bin"), makeCloud(3));
  std::string bytes = readBytes(dir.file("bad.bin"));
  bytes.resize(bytes.size() - 5); // 43 bytes: two records and 11 stray bytes
  writeBytes(dir.file("bad.bin"), bytes);
  expectSequenceError([&] { pcl_wgicp::loadKittiBin(dir.file("bad.bin")); },
                      { dir.file("bad.bin"), "43", "multiple of 16", "byte 32" });
}

TEST(Sequence, KittiBinNonFiniteNamesPointAndOffset)
{
  TempDir dir;
  pcl::PointCloud<pcl::PointXYZI> cloud = makeCloud(5);
  cloud[3].y = std::numeric_limits<float>::quiet_NaN();
  pcl_wgicp::saveKittiBin(dir.file("nan.bin"), cloud);
  expectSequenceError([&] { pcl_wgicp::loadKittiBin(dir.file("nan.bin")); },
                      { dir.file("nan.bin"), "point 3", "byte 48", "non-finite" });
}

TEST(Sequence, MissingFileIsAnError)
{
  TempDir dir;
  expectSequenceError([&] { pcl_wgicp::loadKittiBin(dir.file("none.bin")); },
                      { dir.file("none.bin"), "cannot open" });
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("none.pcd")); },
                      { "cannot open" });
  expectSequenceError([&] { pcl_wgicp::loadKittiPoses(dir.file("none.txt")); },
                      { "cannot open" });
}

TEST(Sequence, RealKittiBinFrame)
{
  PCL_WGICP_REQUIRE_DATA("kitti_bin_frames/000000.bin");
  const std::string path = pcl_wgicp_test::dataPath("kitti_bin_frames/000000.bin");
  const auto cloud = pcl_wgicp::loadKittiBin(path);
  EXPECT_EQ(cloud->size() * 16, fs::file_size(path));
  EXPECT_GT(cloud->size(), 100000u);
  double max_range = 0.0;
  for (const auto& p : *cloud)
    max_range = std::max(max_range, static_cast<double>(p.getVector3fMap().norm()));
  EXPECT_GT(max_range, 40.0); // a street scan, not garbage
  EXPECT_LT(max_range, 200.0);
}

// ---- PCD
// -------------------------------------------------------------------------------------

TEST(Sequence, PcdRoundTripAllEncodings)
{
  TempDir dir;
  const pcl::PointCloud<pcl::PointXYZI> cloud = makeCloud(57);
  pcl::io::savePCDFileASCII(dir.file("a.pcd"), cloud);
  pcl::io::savePCDFileBinary(dir.file("b.pcd"), cloud);
  pcl::io::savePCDFileBinaryCompressed(dir.file("c.pcd"), cloud);
  for (const char* name : { "a.pcd", "b.pcd", "c.pcd" }) {
    const auto loaded = pcl_wgicp::loadPcd(dir.file(name));
    ASSERT_EQ(loaded->size(), cloud.size()) << name;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      // ascii is written with 8 significant digits
      EXPECT_NEAR((*loaded)[i].x, cloud[i].x, 1e-6) << name;
      EXPECT_NEAR((*loaded)[i].y, cloud[i].y, 1e-6) << name;
      EXPECT_NEAR((*loaded)[i].z, cloud[i].z, 1e-6) << name;
      EXPECT_NEAR((*loaded)[i].intensity, cloud[i].intensity, 1e-6) << name;
    }
  }
}

TEST(Sequence, PcdWithoutIntensityReadsZero)
{
  TempDir dir;
  pcl::PointCloud<pcl::PointXYZ> cloud;
  cloud.push_back(pcl::PointXYZ(1.f, 2.f, 3.f));
  cloud.push_back(pcl::PointXYZ(4.f, 5.f, 6.f));
  pcl::io::savePCDFileBinary(dir.file("xyz.pcd"), cloud);
  const auto loaded = pcl_wgicp::loadPcd(dir.file("xyz.pcd"));
  ASSERT_EQ(loaded->size(), 2u);
  EXPECT_EQ((*loaded)[1].y, 5.f);
  EXPECT_EQ((*loaded)[1].intensity, 0.f);
}

TEST(Sequence, PcdPerPointTimeField)
{
  // An Ouster-style field: t in nanoseconds from the start of the sweep (uint32).
  TempDir dir;
  std::ofstream(dir.file("timed.pcd"))
      << "# .PCD v0.7\nVERSION 0.7\n"
         "FIELDS x y z intensity t\nSIZE 4 4 4 4 4\n"
         "TYPE F F F F U\nCOUNT 1 1 1 1 1\nWIDTH 3\n"
         "HEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\n"
         "DATA ascii\n1 2 3 0.5 0\n4 5 6 0.5 50000000\n"
         "7 8 9 0.5 100000000\n";
  pcl_wgicp::io::PointTimes times;
  const auto loaded = pcl_wgicp::loadPcd(dir.file("timed.pcd"), &times);
  ASSERT_EQ(loaded->size(), 3u);
  EXPECT_EQ((*loaded)[2].z, 9.f);
  EXPECT_EQ(times.field, "t");
  ASSERT_EQ(times.values.size(), 3u);
  EXPECT_EQ(times.values[2], 1e8); // read as double: exact
  // Without the field (or without asking) there are no times.
  pcl::PointCloud<pcl::PointXYZ> plain;
  plain.push_back(pcl::PointXYZ(1.f, 2.f, 3.f));
  pcl::io::savePCDFileBinary(dir.file("plain.pcd"), plain);
  pcl_wgicp::loadPcd(dir.file("plain.pcd"), &times);
  EXPECT_TRUE(times.field.empty());
  EXPECT_TRUE(times.values.empty());
  EXPECT_TRUE(pcl_wgicp::io::isTimeField("timestamp"));
  EXPECT_FALSE(pcl_wgicp::io::isTimeField("intensity"));
}

TEST(Sequence, PcdTruncatedBinaryNamesByteOffset)
{
  TempDir dir;
  pcl::io::savePCDFileBinary(dir.file("t.pcd"), makeCloud(100));
  std::string bytes = readBytes(dir.file("t.pcd"));
  const std::size_t data_start = bytes.size() - 1600;
  bytes.resize(bytes.size() - 100);
  writeBytes(dir.file("t.pcd"), bytes);
  expectSequenceError(
      [&] { pcl_wgicp::loadPcd(dir.file("t.pcd")); },
      { dir.file("t.pcd"), "truncated", "byte " + std::to_string(data_start), "1600" });
}

// A header claiming 4e9 points on a 10-point file: a readable error, not
// std::bad_alloc from sizing the data buffer (scripts/bad_input_matrix.sh case 10).
TEST(Sequence, PcdHeaderClaimingBillionsOfPointsIsAnError)
{
  TempDir dir;
  pcl::io::savePCDFileBinary(dir.file("h.pcd"), makeCloud(10));
  std::string bytes = readBytes(dir.file("h.pcd"));
  for (const char* key : { "WIDTH 10", "POINTS 10" }) {
    const std::size_t at = bytes.find(key);
    ASSERT_NE(at, std::string::npos);
    bytes.replace(
        at, std::strlen(key), std::string(key, std::strlen(key) - 2) + "4000000000");
  }
  writeBytes(dir.file("h.pcd"), bytes);
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("h.pcd")); },
                      { dir.file("h.pcd"), "4000000000" });
}

// The reader refuses headers claiming more than 128 points per byte of the file before
// PCL allocates; the most compressible real cloud, identical points in
// binary_compressed, must stay well inside that bound and load.
TEST(Sequence, PcdCompressedIdenticalPointsLoad)
{
  TempDir dir;
  pcl::PointCloud<pcl::PointXYZI> cloud;
  cloud.resize(200000);
  for (auto& p : cloud)
    p.x = p.y = p.z = p.intensity = 0.0f;
  pcl::io::savePCDFileBinaryCompressed(dir.file("z.pcd"), cloud);
  const auto bytes = std::filesystem::file_size(dir.file("z.pcd"));
  EXPECT_LT(200000.0 / static_cast<double>(bytes), 64.0) << bytes << " bytes";
  const auto loaded = pcl_wgicp::loadPcd(dir.file("z.pcd"));
  ASSERT_EQ(loaded->size(), 200000u);
  EXPECT_EQ((*loaded)[199999].x, 0.0f);
}

TEST(Sequence, PcdTruncatedCompressedIsAnError)
{
  TempDir dir;
  pcl::io::savePCDFileBinaryCompressed(dir.file("c.pcd"), makeCloud(100));
  std::string bytes = readBytes(dir.file("c.pcd"));
  bytes.resize(bytes.size() - 10);
  writeBytes(dir.file("c.pcd"), bytes);
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("c.pcd")); },
                      { dir.file("c.pcd"), "truncated", "compressed" });
}

TEST(Sequence, PcdCorruptAsciiNamesLine)
{
  TempDir dir;
  const std::string header
      = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
        "COUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\n"
        "DATA ascii\n";
  writeText(dir.file("short_line.pcd"), header + "1 2 3\n4 5\n7 8 9\n");
  expectSequenceError(
      [&] { pcl_wgicp::loadPcd(dir.file("short_line.pcd")); },
      { dir.file("short_line.pcd"), "line 13", "expected 3 values, found 2" });
  writeText(dir.file("word.pcd"), header + "1 2 3\n4 5 6\n7 eight 9\n");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("word.pcd")); },
                      { "line 14", "'eight' is not a number" });
  writeText(dir.file("few.pcd"), header + "1 2 3\n4 5 6\n");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("few.pcd")); },
                      { "truncated", "2 data lines", "POINTS = 3" });
}

TEST(Sequence, PcdCorruptHeaderIsAnError)
{
  TempDir dir;
  // PCL's readHeader accepts these two (and PCL's read() crashes on the first).
  writeText(dir.file("garbage.pcd"), "this is not a point cloud\n");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("garbage.pcd")); },
                      { dir.file("garbage.pcd"), "no FIELDS or no DATA line" });
  writeText(dir.file("nodata.pcd"), "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\n");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("nodata.pcd")); },
                      { "no FIELDS or no DATA line" });
  writeText(dir.file("mismatch.pcd"),
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\n"
            "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("mismatch.pcd")); },
                      { dir.file("mismatch.pcd"), "rejects the header" });
  writeText(dir.file("points.pcd"),
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
            "WIDTH 2\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("points.pcd")); },
                      { "rejects the header", "POINTS" });
  writeText(dir.file("noxyz.pcd"),
            "VERSION 0.7\nFIELDS a b\nSIZE 4 4\nTYPE F F\n"
            "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("noxyz.pcd")); },
                      { "no x, y and z" });
}

TEST(Sequence, PcdTruncatedHeaderIsAnError)
{
  TempDir dir;
  // Cut inside the header, before WIDTH/HEIGHT/POINTS/DATA.
  writeText(dir.file("cut.pcd"),
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\n"
            "TYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEI");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("cut.pcd")); },
                      { dir.file("cut.pcd"), "header" });
  // Cut right after a complete header line but before DATA.
  writeText(dir.file("cut2.pcd"),
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
            "WIDTH 1\nHEIGHT 1\nPOINTS 1\n");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("cut2.pcd")); },
                      { dir.file("cut2.pcd"), "no FIELDS or no DATA line" });
}

TEST(Sequence, PcdWrongFieldCountIsAnError)
{
  TempDir dir;
  // TYPE and COUNT with more entries than FIELDS.
  writeText(dir.file("type.pcd"),
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F F\n"
            "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("type.pcd")); },
                      { dir.file("type.pcd"), "rejects the header" });
  writeText(dir.file("count.pcd"),
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
            "COUNT 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n"
            "1 2 3\n");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("count.pcd")); },
                      { "rejects the header" });
  // A TYPE/SIZE pair PCL's readHeader accepts but cannot decode (it reads garbage).
  writeText(dir.file("size.pcd"),
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 3 4\nTYPE F F F\n"
            "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("size.pcd")); },
                      { dir.file("size.pcd"), "field 'y'", "invalid SIZE/TYPE" });
  writeText(dir.file("kind.pcd"),
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F Q F\n"
            "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("kind.pcd")); },
                      { "field 'y'", "invalid SIZE/TYPE" });
}

TEST(Sequence, PcdDataSizeMismatchIsAnError)
{
  TempDir dir;
  // Binary: one byte short of 100 points.
  pcl::io::savePCDFileBinary(dir.file("short.pcd"), makeCloud(100));
  std::string bytes = readBytes(dir.file("short.pcd"));
  bytes.pop_back();
  writeBytes(dir.file("short.pcd"), bytes);
  expectSequenceError(
      [&] { pcl_wgicp::loadPcd(dir.file("short.pcd")); },
      { dir.file("short.pcd"), "truncated", "needs 1600 bytes", "ends after 1599" });
  // Compressed: the stored uncompressed size disagrees with POINTS x point size.
  pcl::io::savePCDFileBinaryCompressed(dir.file("usize.pcd"), makeCloud(100));
  bytes = readBytes(dir.file("usize.pcd"));
  const std::size_t data = bytes.find("DATA binary_compressed\n") + 23;
  const std::uint32_t wrong = 10000;
  std::memcpy(&bytes[data + 4], &wrong, 4);
  writeBytes(dir.file("usize.pcd"), bytes);
  expectSequenceError(
      [&] { pcl_wgicp::loadPcd(dir.file("usize.pcd")); },
      { dir.file("usize.pcd"), "corrupt", "10000 uncompressed bytes", "needs 1600" });
  // Ascii: more data lines than POINTS.
  writeText(dir.file("long.pcd"),
            "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
            "WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n4 5 6\n");
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("long.pcd")); },
                      { "line 10", "more data lines than POINTS = 1" });
}

TEST(Sequence, PcdCompressedGarbageIsAnError)
{
  TempDir dir;
  pcl::io::savePCDFileBinaryCompressed(dir.file("g.pcd"), makeCloud(100));
  std::string bytes = readBytes(dir.file("g.pcd"));
  const std::size_t data = bytes.find("DATA binary_compressed\n") + 23;
  ASSERT_LT(data + 8, bytes.size());
  for (std::size_t i = data + 8; i < bytes.size(); ++i) // keep the two size words
    bytes[i] = static_cast<char>(i * 131 + 7);
  writeBytes(dir.file("g.pcd"), bytes);
  expectSequenceError([&] { pcl_wgicp::loadPcd(dir.file("g.pcd")); },
                      { dir.file("g.pcd"),
                        "corrupt",
                        "does not decompress",
                        "byte " + std::to_string(data + 8) });
  // An absurd compressed size: truncated.
  bytes = readBytes(dir.file("g.pcd"));
  const std::uint32_t huge = 0x00ffffff;
  std::memcpy(&bytes[data], &huge, 4);
  writeBytes(dir.file("g.pcd"), bytes);
  expectSequenceError(
      [&] { pcl_wgicp::loadPcd(dir.file("g.pcd")); },
      { "truncated", "compressed data", std::to_string(huge) + " bytes" });
}

// ---- poses and calibration
// -------------------------------------------------------------------

TEST(Sequence, PoseFileRoundTrip)
{
  TempDir dir;
  pcl_wgicp::PoseVector poses;
  for (int i = 0; i < 7; ++i)
    poses.push_back(somePose(0.1 * i, 1.5 * i));
  pcl_wgicp::saveKittiPoses(dir.file("poses.txt"), poses);
  const pcl_wgicp::PoseVector loaded = pcl_wgicp::loadKittiPoses(dir.file("poses.txt"));
  ASSERT_EQ(loaded.size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_LT((loaded[i] - poses[i]).cwiseAbs().maxCoeff(),
              1e-8); // %.9e: 10 significant digits
    EXPECT_EQ(loaded[i].row(3), Eigen::RowVector4d(0, 0, 0, 1));
  }
}

TEST(Sequence, PoseFileMalformedLines)
{
  TempDir dir;
  const std::string good = "1 0 0 0 0 1 0 0 0 0 1 0\n";
  writeText(dir.file("eleven.txt"), good + "1 0 0 0 0 1 0 0 0 0 1\n");
  expectSequenceError(
      [&] { pcl_wgicp::loadKittiPoses(dir.file("eleven.txt")); },
      { dir.file("eleven.txt"), "line 2", "expected 12 numbers, found 11" });
  writeText(dir.file("thirteen.txt"), "1 0 0 0 0 1 0 0 0 0 1 0 5\n");
  expectSequenceError([&] { pcl_wgicp::loadKittiPoses(dir.file("thirteen.txt")); },
                      { "line 1", "found 13" });
  writeText(dir.file("nan.txt"), good + good + "1 0 0 nan 0 1 0 0 0 0 1 0\n");
  expectSequenceError([&] { pcl_wgicp::loadKittiPoses(dir.file("nan.txt")); },
                      { "line 3", "value 4", "not finite" });
  writeText(dir.file("inf.txt"), "1 0 0 0 0 1 0 0 0 0 1 -inf\n");
  expectSequenceError([&] { pcl_wgicp::loadKittiPoses(dir.file("inf.txt")); },
                      { "line 1", "value 12", "not finite" });
  writeText(dir.file("word.txt"), "1 0 0 0 0 1 0 0 0 0 1 0x\n");
  expectSequenceError([&] { pcl_wgicp::loadKittiPoses(dir.file("word.txt")); },
                      { "line 1", "'0x' is not a number" });
  writeText(dir.file("blank.txt"), good + "\n" + good);
  expectSequenceError([&] { pcl_wgicp::loadKittiPoses(dir.file("blank.txt")); },
                      { "line 2", "blank line" });
  writeText(dir.file("empty.txt"), "\n\n");
  expectSequenceError([&] { pcl_wgicp::loadKittiPoses(dir.file("empty.txt")); },
                      { "no poses" });
  // trailing blank lines and CRLF line ends are fine
  writeText(dir.file("trailing.txt"), good + "1 0 0 5 0 1 0 0 0 0 1 0\r\n\n\n");
  const auto poses = pcl_wgicp::loadKittiPoses(dir.file("trailing.txt"));
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[1](0, 3), 5.0);
}

TEST(Sequence, CalibrationTrAndRawRT)
{
  TempDir dir;
  const Eigen::Matrix4d tr = pcl_wgicp::kitti00VelodyneToCamera();
  std::string text = "P0: 7.1e+02 0 6.0e+02 0 0 7.1e+02 1.8e+02 0 0 0 1 0\nTr:";
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c)
      text += " " + std::to_string(tr(r, c));
  writeText(dir.file("calib.txt"), text + "\n");
  EXPECT_LT((pcl_wgicp::loadKittiCalibration(dir.file("calib.txt")) - tr)
                .cwiseAbs()
                .maxCoeff(),
            1e-6);
  writeText(dir.file("velo_to_cam.txt"),
            "calib_time: 25-May-2012\nR: 0 -1 0 0 0 -1 1 0 0\n"
            "T: -0.01 -0.06 -0.27\n");
  const Eigen::Matrix4d raw
      = pcl_wgicp::loadKittiCalibration(dir.file("velo_to_cam.txt"));
  EXPECT_EQ(raw(0, 1), -1.0);
  EXPECT_EQ(raw(2, 0), 1.0);
  EXPECT_EQ(raw(1, 3), -0.06);
  writeText(dir.file("none.txt"), "P0: 1 2 3\n");
  expectSequenceError([&] { pcl_wgicp::loadKittiCalibration(dir.file("none.txt")); },
                      { dir.file("none.txt"), "no 'Tr:' line" });
  writeText(dir.file("short.txt"), "Tr: 1 0 0 0 0 1 0 0 0 0 1\n");
  expectSequenceError([&] { pcl_wgicp::loadKittiCalibration(dir.file("short.txt")); },
                      { "line 1", "found 11" });
}

TEST(Sequence, CameraToLidarConjugatesByTr)
{
  const Eigen::Matrix4d tr = pcl_wgicp::kitti00VelodyneToCamera();
  // Tr of KITTI 00 is (nearly) a rotation: lidar x forward = camera z forward.
  EXPECT_NEAR((tr.topLeftCorner<3, 3>().determinant()), 1.0, 1e-5);
  EXPECT_NEAR(tr(2, 0), 1.0, 1e-3);
  pcl_wgicp::PoseVector camera{ Eigen::Matrix4d::Identity(), somePose(0.3, 2.0) };
  // The camera moving 10 m forward (camera +z) is the lidar moving ~10 m forward (lidar
  // +x).
  Eigen::Matrix4d forward = Eigen::Matrix4d::Identity();
  forward(2, 3) = 10.0;
  camera.push_back(forward);
  const pcl_wgicp::PoseVector lidar = pcl_wgicp::cameraToLidarPoses(camera, tr);
  ASSERT_EQ(lidar.size(), 3u);
  EXPECT_LT((lidar[0] - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  // Same motion, two frames: Tr · T_lidar · p = T_cam · Tr · p for any point p.
  const Eigen::Vector4d p(3.0, -1.0, 0.5, 1.0);
  EXPECT_LT((tr * lidar[1] * p - camera[1] * tr * p).norm(), 1e-12);
  EXPECT_NEAR(lidar[2](0, 3), 10.0, 0.01);
  EXPECT_NEAR(lidar[2](1, 3), 0.0, 0.1);
  EXPECT_NEAR(lidar[2](2, 3), 0.0, 0.1);
}

TEST(Sequence, RealReferencePoses)
{
  PCL_WGICP_REQUIRE_DATA("kitti_raw_0005_even/poses_reference.txt");
  const auto poses = pcl_wgicp::loadKittiPoses(
      pcl_wgicp_test::dataPath("kitti_raw_0005_even/poses_reference.txt"));
  ASSERT_EQ(poses.size(), 77u);
  EXPECT_LT((poses[0] - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff(), 1e-9);
  for (const auto& T : poses) // rotations are orthonormal to the printed precision
    EXPECT_LT((T.topLeftCorner<3, 3>() * T.topLeftCorner<3, 3>().transpose()
               - Eigen::Matrix3d::Identity())
                  .cwiseAbs()
                  .maxCoeff(),
              1e-6);
  EXPECT_NEAR(
      (poses[1].col(3) - poses[0].col(3)).norm(), 0.7, 0.2); // ~0.7 m between files
}

TEST(Sequence, RealOdometryGroundTruthToLidar)
{
  PCL_WGICP_REQUIRE_DATA("kitti_odometry_poses/00.txt");
  const auto camera = pcl_wgicp::loadKittiPoses(
      pcl_wgicp_test::dataPath("kitti_odometry_poses/00.txt"));
  ASSERT_EQ(camera.size(), 4541u);
  const auto lidar
      = pcl_wgicp::cameraToLidarPoses(camera, pcl_wgicp::kitti00VelodyneToCamera());
  // The car drives on a nearly flat road: in lidar coordinates height changes are small
  // compared with the distance travelled, and the first 100 frames go forward along +x.
  EXPECT_GT(lidar[100](0, 3), 40.0);
  EXPECT_LT(std::abs(lidar[100](2, 3)), 3.0);
}

// ---- LidarSequence
// ---------------------------------------------------------------------------

TEST(Sequence, FolderOfBinSortedByName)
{
  TempDir dir;
  fs::create_directories(dir.path() / "velodyne");
  for (const char* name : { "000002.bin", "000000.bin", "000001.bin" })
    pcl_wgicp::saveKittiBin((dir.path() / "velodyne" / name).string(),
                            makeCloud(10 + static_cast<std::size_t>(name[5] - '0')));
  writeText((dir.path() / "velodyne" / "notes.txt").string(), "not a frame");
  const pcl_wgicp::LidarSequence sequence(dir.path().string()); // finds velodyne/
  ASSERT_EQ(sequence.size(), 3u);
  EXPECT_EQ(sequence.getFormat(), pcl_wgicp::LidarSequence::Format::KITTI_BIN);
  EXPECT_EQ(fs::path(sequence.getFramePaths()[0]).filename(), "000000.bin");
  EXPECT_EQ(fs::path(sequence.getFramePaths()[2]).filename(), "000002.bin");
  for (std::size_t i = 0; i < 3; ++i) {
    const auto cloud = sequence.load(i);
    EXPECT_EQ(cloud->size(), 10 + i);
    EXPECT_EQ(cloud->header.seq, i);
  }
  EXPECT_THROW(sequence.load(3), std::out_of_range);
}

TEST(Sequence, FolderOfPcdAndBadFolders)
{
  TempDir dir;
  pcl::io::savePCDFileBinary(dir.file("b.pcd"), makeCloud(4));
  pcl::io::savePCDFileBinary(dir.file("a.pcd"), makeCloud(3));
  const pcl_wgicp::LidarSequence sequence(dir.path().string());
  ASSERT_EQ(sequence.size(), 2u);
  EXPECT_EQ(sequence.getFormat(), pcl_wgicp::LidarSequence::Format::PCD);
  EXPECT_EQ(sequence.load(0)->size(), 3u);

  pcl_wgicp::saveKittiBin(dir.file("c.bin"), makeCloud(2));
  expectSequenceError([&] { pcl_wgicp::LidarSequence s(dir.path().string()); },
                      { "both .pcd and .bin" });
  fs::create_directories(dir.path() / "empty");
  expectSequenceError(
      [&] { pcl_wgicp::LidarSequence s((dir.path() / "empty").string()); },
      { "no .pcd or .bin" });
  expectSequenceError([&] { pcl_wgicp::LidarSequence s(dir.file("missing")); },
                      { "is not a folder" });
}

TEST(Sequence, RealRawDrivePcdFolder)
{
  PCL_WGICP_REQUIRE_DATA("kitti_raw_0005_even/pcd");
  const pcl_wgicp::LidarSequence sequence(
      pcl_wgicp_test::dataPath("kitti_raw_0005_even"));
  ASSERT_EQ(sequence.size(), 77u);
  EXPECT_EQ(fs::path(sequence.getFramePaths()[1]).filename(), "0000000002.pcd");
  const auto cloud = sequence.load(0);
  EXPECT_GT(cloud->size(), 100000u);
  EXPECT_TRUE(cloud->is_dense);
  bool some_intensity = false;
  for (const auto& p : *cloud)
    some_intensity = some_intensity || p.intensity > 0.0f;
  EXPECT_TRUE(some_intensity);
}

} // namespace test_sequence_io
