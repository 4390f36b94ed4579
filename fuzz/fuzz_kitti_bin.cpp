// Fuzz target: loadKittiBin. Any input must load a dense, finite cloud of size / 16
// points or throw SequenceError.
#include "fuzz_check.h"
#include "fuzz_input_file.h"

#include <pcl_wgicp/io/sequence.h>

#include <cmath>

extern "C" int
LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  static pcl_wgicp_fuzz::InputFile file(".bin");
  try {
    const auto cloud = pcl_wgicp::loadKittiBin(file.write(data, size));
    PCL_WGICP_FUZZ_CHECK(size % 16 == 0);
    PCL_WGICP_FUZZ_CHECK(cloud->size() == size / 16 && cloud->is_dense);
    for (const auto& p : *cloud)
      PCL_WGICP_FUZZ_CHECK(std::isfinite(p.x) && std::isfinite(p.y)
                           && std::isfinite(p.z) && std::isfinite(p.intensity));
  } catch (const pcl_wgicp::SequenceError&) {
  }
  return 0;
}
