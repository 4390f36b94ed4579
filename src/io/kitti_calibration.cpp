#include <pcl_wgicp/io/kitti_calibration.h>

#include "text_file.h"

namespace pcl_wgicp
{
namespace io
{

using namespace detail; // the text-file helpers of text_file.h

Eigen::Matrix4d
loadKittiCalibration(const std::string& path)
{
  const std::vector<std::string> lines = splitLines(readWholeFile(path));
  bool have_r = false, have_t = false;
  double r[9], t[3];
  for (std::size_t k = 0; k < lines.size(); ++k) {
    const std::vector<std::string> words = splitWords(lines[k]);
    if (words.empty())
      continue;
    if (words[0] == "Tr:") {
      double v[12];
      parseFiniteNumbers(path, k + 1, words, 1, 12, v);
      return matrixFromRowMajor3x4(v);
    }
    if (words[0] == "R:") {
      parseFiniteNumbers(path, k + 1, words, 1, 9, r);
      have_r = true;
    } else if (words[0] == "T:") {
      parseFiniteNumbers(path, k + 1, words, 1, 3, t);
      have_t = true;
    }
  }
  if (!have_r || !have_t)
    fail(path,
         "no 'Tr:' line (odometry calib.txt) and no 'R:'/'T:' pair "
         "(calib_velo_to_cam.txt)");
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      m(i, j) = r[3 * i + j];
    m(i, 3) = t[i];
  }
  return m;
}

Eigen::Matrix4d
kitti00VelodyneToCamera()
{
  static const double tr[12]
      = { 4.276802385584e-04,  -9.999672484946e-01, -8.084491683471e-03,
          -1.198459927713e-02, -7.210626507497e-03, 8.081198471645e-03,
          -9.999413164504e-01, -5.403984729748e-02, 9.999738645903e-01,
          4.859485810390e-04,  -7.206933692422e-03, -2.921968648686e-01 };
  return matrixFromRowMajor3x4(tr);
}

} // namespace io
} // namespace pcl_wgicp
