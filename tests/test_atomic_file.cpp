// Output files are never half-written (common/atomic_file.h): the helpers, the
// library's writers that use them, and a writer killed in the middle of a file.
#include "example_runner.h"

#include <pcl_wgicp/common/atomic_file.h>
#include <pcl_wgicp/io/kitti_poses.h>
#include <pcl_wgicp/io/plot_canvas.h>
#include <pcl_wgicp/io/pose_formats.h>

#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_atomic_file
{

using namespace pcl_wgicp;
namespace fs = std::filesystem;

namespace
{

using pcl_wgicp_test::TempDir;

/** Names of the files in a folder. */
std::vector<std::string>
filesIn(const TempDir& dir)
{
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir.path()))
    names.push_back(entry.path().filename().string());
  return names;
}

std::string
contents(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void
writePlain(const std::string& path, const std::string& text)
{
  std::ofstream(path, std::ios::binary) << text;
}

} // namespace

TEST(AtomicFile, WritesTheFileAndLeavesNoTemporary)
{
  const TempDir dir;
  const std::string path = dir / "out.txt";
  common::writeStreamAtomically(path, [](std::ostream& out) { out << "first\n"; });
  EXPECT_EQ(contents(path), "first\n");
  // Replacing an existing file.
  common::writeFileAtomically(path, [&path](const std::string& tmp) {
    EXPECT_NE(tmp, path);
    EXPECT_EQ(fs::path(tmp).parent_path(), fs::path(path).parent_path())
        << "the same folder, so the rename is atomic";
    std::ofstream(tmp) << "second\n";
    return true;
  });
  EXPECT_EQ(contents(path), "second\n");
  EXPECT_EQ(filesIn(dir), std::vector<std::string>{ "out.txt" });
  // Two temporaries for the same name never collide.
  EXPECT_NE(common::temporarySibling(path), common::temporarySibling(path));
  EXPECT_EQ(common::temporarySibling(path).rfind(path + ".tmp-", 0), 0u);
}

TEST(AtomicFile, AFailedWriteKeepsThePreviousFile)
{
  const TempDir dir;
  const std::string path = dir / "out.txt";
  writePlain(path, "previous");
  // The writer throws halfway: its exception passes, the old file stays.
  EXPECT_THROW(common::writeStreamAtomically(path,
                                             [](std::ostream& out) {
                                               out << "half";
                                               throw std::runtime_error("stop");
                                             }),
               std::runtime_error);
  EXPECT_EQ(contents(path), "previous");
  // The writer reports failure.
  try {
    common::writeFileAtomically(path, [](const std::string& tmp) {
      std::ofstream(tmp) << "half";
      return false;
    });
    ADD_FAILURE() << "no exception";
  } catch (const common::FileWriteError& e) {
    EXPECT_EQ(std::string(e.what()), path + ": cannot write the file");
    EXPECT_EQ(e.reason(), "cannot write the file");
  }
  EXPECT_EQ(contents(path), "previous");
  // An uncommitted stream (an early return) leaves nothing behind.
  {
    common::AtomicOutputFile file(path);
    file.stream() << "never committed";
  }
  EXPECT_EQ(contents(path), "previous");
  EXPECT_EQ(filesIn(dir), std::vector<std::string>{ "out.txt" });
}

TEST(AtomicFile, AMissingFolderIsAOneLineError)
{
  const TempDir dir;
  const std::string path = dir / "no/such/folder/out.txt";
  try {
    common::AtomicOutputFile file(path);
    ADD_FAILURE() << "no exception";
  } catch (const common::FileWriteError& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind(path + ": cannot create the file", 0), 0u) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos);
  }
  // A module's writer reports it with its own exception type.
  EXPECT_THROW(io::saveKittiPoses(path, io::PoseVector(1, Eigen::Matrix4d::Identity())),
               io::SequenceError);
}

// The library's writers go through it: a pose file that fails halfway (a non-finite
// pose) and a picture that is never finished leave the previous file.
TEST(AtomicFile, LibraryWritersNeverLeaveAHalfFile)
{
  const TempDir dir;
  const std::string tum = dir / "poses.tum";
  io::Poses poses(3, Eigen::Matrix4d::Identity());
  io::saveTumPoses(tum, poses, { 0.0, 0.1, 0.2 });
  const std::string good = contents(tum);
  EXPECT_EQ(std::count(good.begin(), good.end(), '\n'), 4);
  poses[2](0, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(io::saveTumPoses(tum, poses, { 0.0, 0.1, 0.2 }), io::PoseFormatError);
  EXPECT_EQ(contents(tum), good);

  const std::string kitti = dir / "poses.txt";
  io::saveKittiPoses(kitti, io::PoseVector(2, Eigen::Matrix4d::Identity()));
  EXPECT_EQ(io::loadKittiPoses(kitti).size(), 2u);

  for (const char* name : { "picture.png", "picture.svg" }) {
    const std::string picture = dir / name;
    {
      io::Canvas canvas(picture, 64, 64);
      canvas.line(0, 0, 63, 63, io::Colour{ 0.0, 0.0, 0.0 }, 1.0);
    } // destroyed without finish(): no picture
    EXPECT_FALSE(fs::exists(picture)) << name;
    io::Canvas canvas(picture, 64, 64);
    canvas.line(0, 0, 63, 63, io::Colour{ 0.0, 0.0, 0.0 }, 1.0);
    EXPECT_FALSE(fs::exists(picture)) << "the picture appears only when finished";
    canvas.finish();
    EXPECT_GT(fs::file_size(picture), 0u) << name;
  }
  EXPECT_EQ(filesIn(dir).size(), 4u) << "no temporaries left";
}

// A program killed while it writes leaves the previous file under the final name; only
// a temporary sibling remains.
TEST(AtomicFile, AWriterKilledMidFileLeavesThePreviousFile)
{
  const TempDir dir;
  const std::string path = dir / "big.bin";
  writePlain(path, "previous");
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) { // writes forever, a megabyte at a time
    common::AtomicOutputFile file(path, true);
    const std::string block(1 << 20, 'x');
    for (;;) {
      file.stream().write(block.data(), static_cast<std::streamsize>(block.size()));
      file.stream().flush();
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  // Wait until the child has written part of the file, then kill it.
  std::uintmax_t written = 0;
  for (int i = 0; i < 2000 && written < (4u << 20); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    for (const auto& entry : fs::directory_iterator(dir.path()))
      if (entry.path().filename().string() != "big.bin")
        written = entry.file_size();
  }
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_GE(written, 4u << 20) << "the child wrote part of the file before it died";
  EXPECT_EQ(contents(path), "previous");
  EXPECT_EQ(filesIn(dir).size(), 2u) << "the final file and the stale temporary";
}

} // namespace test_atomic_file
