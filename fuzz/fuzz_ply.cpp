// Fuzz target: loadPly (PCL's PLY parser behind our checks). Any input must load a
// consistent cloud or throw SequenceError.
#include "fuzz_check.h"
#include "fuzz_input_file.h"

#include <pcl_wgicp/io/sequence.h>

extern "C" int
LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  static pcl_wgicp_fuzz::InputFile file(".ply");
  try {
    const auto cloud = pcl_wgicp::loadPly(file.write(data, size));
    PCL_WGICP_FUZZ_CHECK(cloud);
    PCL_WGICP_FUZZ_CHECK(cloud->size()
                         == static_cast<std::size_t>(cloud->width) * cloud->height);
  } catch (const pcl_wgicp::SequenceError&) {
  }
  return 0;
}
