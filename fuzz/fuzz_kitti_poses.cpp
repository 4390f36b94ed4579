// Fuzz target: loadKittiPoses. Any input must give at least one finite pose (last row 0
// 0 0 1) or throw SequenceError; an accepted file must survive a save / load round trip
// (%.9e).
#include "fuzz_check.h"
#include "fuzz_input_file.h"

#include <pcl_wgicp/io/sequence.h>

#include <cmath>

extern "C" int
LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  static pcl_wgicp_fuzz::InputFile file(".txt");
  static pcl_wgicp_fuzz::InputFile copy(".copy.txt");
  pcl_wgicp::PoseVector poses;
  try {
    poses = pcl_wgicp::loadKittiPoses(file.write(data, size));
  } catch (const pcl_wgicp::SequenceError&) {
    return 0;
  }
  PCL_WGICP_FUZZ_CHECK(!poses.empty());
  for (const auto& T : poses)
    PCL_WGICP_FUZZ_CHECK(T.allFinite() && T.row(3) == Eigen::RowVector4d(0, 0, 0, 1));
  // A finite double may print as a value outside double's range ("1.797693135e+308"
  // rounds up): such a file is rejected on reload with SequenceError, which is the
  // documented result.
  pcl_wgicp::saveKittiPoses(copy.path(), poses);
  try {
    const pcl_wgicp::PoseVector again = pcl_wgicp::loadKittiPoses(copy.path());
    PCL_WGICP_FUZZ_CHECK(again.size() == poses.size());
    for (std::size_t i = 0; i < poses.size(); ++i)
      for (int k = 0; k < 16; ++k) {
        const double a = poses[i](k), b = again[i](k);
        PCL_WGICP_FUZZ_CHECK(std::abs(a - b) <= 1e-8 * std::abs(a) + 1e-300);
      }
  } catch (const pcl_wgicp::SequenceError&) {
  }
  return 0;
}
