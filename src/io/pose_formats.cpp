#include <pcl_wgicp/io/pose_formats.h>

#include <pcl_wgicp/common/atomic_file.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace pcl_wgicp
{
namespace io
{

std::vector<double>
uniformTimestamps(std::size_t count, double period)
{
  std::vector<double> t(count);
  for (std::size_t i = 0; i < count; ++i)
    t[i] = static_cast<double>(i) * period;
  return t;
}

std::vector<double>
sequenceTimestamps(const std::string& folder, std::size_t count)
{
  namespace fs = std::filesystem;
  const fs::path dir(folder);
  for (const fs::path& candidate :
       { dir / "times.txt", dir.parent_path() / "times.txt" }) {
    std::ifstream in(candidate);
    std::vector<double> t;
    double v = 0.0;
    while (t.size() < count && in >> v && std::isfinite(v))
      t.push_back(v);
    if (count > 0 && t.size() == count)
      return t;
  }
  return uniformTimestamps(count);
}

void
saveTumPoses(const std::string& path,
             const Poses& poses,
             const std::vector<double>& timestamps)
{
  if (poses.size() != timestamps.size())
    throw PoseFormatError(path + ": " + std::to_string(poses.size()) + " poses but "
                          + std::to_string(timestamps.size()) + " time stamps");
  common::writeStreamAtomically<PoseFormatError>(path, [&](std::ostream& out) {
    out << "# timestamp tx ty tz qx qy qz qw\n";
    char line[256];
    for (std::size_t i = 0; i < poses.size(); ++i) {
      const Eigen::Matrix4d& T = poses[i];
      if (!T.allFinite() || !std::isfinite(timestamps[i]))
        throw PoseFormatError(path + ": pose " + std::to_string(i) + " is not finite");
      // The nearest rotation to the 3×3 block, so accumulated rounding does not skew
      // the quaternion.
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
          T.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
      if (R.determinant() < 0.0)
        throw PoseFormatError(path + ": pose " + std::to_string(i)
                              + " is a reflection, not a rotation");
      Eigen::Quaterniond q(R);
      q.normalize();
      if (q.w() < 0.0)
        q.coeffs() = -q.coeffs(); // one of the two equal quaternions, w >= 0
      std::snprintf(line,
                    sizeof(line),
                    "%.6f %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n",
                    timestamps[i],
                    T(0, 3),
                    T(1, 3),
                    T(2, 3),
                    q.x(),
                    q.y(),
                    q.z(),
                    q.w());
      out << line;
    }
  });
}

StampedPoses
loadTumPoses(const std::string& path)
{
  std::ifstream in(path);
  if (!in)
    throw PoseFormatError(path + ": cannot open");
  StampedPoses result;
  std::string line;
  std::size_t number = 0;
  while (std::getline(in, line)) {
    ++number;
    const std::size_t first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#')
      continue;
    std::istringstream fields(line);
    double v[8];
    int n = 0;
    bool numbers = true;
    for (std::string token; fields >> token; ++n) {
      char* end = nullptr;
      const double x = std::strtod(token.c_str(), &end); // also reads "nan" and "inf"
      numbers = numbers && end && *end == '\0';
      if (n < 8)
        v[n] = x;
    }
    if (n != 8 || !numbers)
      throw PoseFormatError(path + ":" + std::to_string(number)
                            + ": expected 8 numbers (timestamp tx ty tz qx qy qz qw)");
    for (const double x : v)
      if (!std::isfinite(x))
        throw PoseFormatError(path + ":" + std::to_string(number)
                              + ": value is not finite");
    Eigen::Quaterniond q(v[7], v[4], v[5], v[6]);
    if (!(q.norm() > 1e-9))
      throw PoseFormatError(path + ":" + std::to_string(number)
                            + ": zero-length quaternion");
    q.normalize();
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = q.toRotationMatrix();
    T.topRightCorner<3, 1>() << v[1], v[2], v[3];
    result.timestamps.push_back(v[0]);
    result.poses.push_back(T);
  }
  if (in.bad())
    throw PoseFormatError(path + ": read error");
  return result;
}

} // namespace io
} // namespace pcl_wgicp
