#include <pcl_wgicp/io/kitti_poses.h>

#include <pcl_wgicp/common/atomic_file.h>

#include "text_file.h"

#include <Eigen/LU>

#include <cstdio>
#include <cstring>

namespace pcl_wgicp
{
namespace io
{

using namespace detail; // the text-file helpers of text_file.h

PoseVector
loadKittiPoses(const std::string& path)
{
  const std::vector<std::string> lines = splitLines(readWholeFile(path));
  PoseVector poses;
  std::size_t first_blank = 0;
  for (std::size_t k = 0; k < lines.size(); ++k) {
    const std::vector<std::string> words = splitWords(lines[k]);
    if (words.empty()) {
      if (first_blank == 0)
        first_blank = k + 1;
      continue;
    }
    if (first_blank != 0)
      fail(path,
           "line " + std::to_string(first_blank)
               + ": blank line inside the pose list (frame numbering would shift)");
    double v[12];
    parseFiniteNumbers(path, k + 1, words, 0, 12, v);
    poses.push_back(matrixFromRowMajor3x4(v));
  }
  if (poses.empty())
    fail(path, "no poses (empty file)");
  return poses;
}

void
saveKittiPoses(const std::string& path, const PoseVector& poses)
{
  common::writeStreamAtomically<SequenceError>(path, [&](std::ostream& out) {
    char number[32];
    for (const Eigen::Matrix4d& T : poses)
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) {
          std::snprintf(number, sizeof number, "%.9e", T(r, c));
          out << number << ((r == 2 && c == 3) ? '\n' : ' ');
        }
  });
}

PoseVector
cameraToLidarPoses(const PoseVector& camera_poses, const Eigen::Matrix4d& velo_to_cam)
{
  const Eigen::Matrix4d inverse = velo_to_cam.inverse();
  PoseVector lidar;
  lidar.reserve(camera_poses.size());
  for (const Eigen::Matrix4d& T : camera_poses)
    lidar.push_back(inverse * T * velo_to_cam);
  return lidar;
}

} // namespace io
} // namespace pcl_wgicp
