// Fuzz target: loadKittiCalibration (odometry `Tr:` line or raw-data `R:` / `T:`
// lines). Any input must give a finite transform with last row 0 0 0 1 or throw
// SequenceError.
#include "fuzz_check.h"
#include "fuzz_input_file.h"

#include <pcl_wgicp/io/sequence.h>

extern "C" int
LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  static pcl_wgicp_fuzz::InputFile file(".txt");
  try {
    const Eigen::Matrix4d T = pcl_wgicp::loadKittiCalibration(file.write(data, size));
    PCL_WGICP_FUZZ_CHECK(T.allFinite() && T.row(3) == Eigen::RowVector4d(0, 0, 0, 1));
  } catch (const pcl_wgicp::SequenceError&) {
  }
  return 0;
}
