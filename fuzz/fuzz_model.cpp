// Fuzz target: the model file reader (readModelFromBuffer, which loadModel calls on the
// file's bytes). Each input is parsed twice: as it is (header checks, checksum) and
// with the header's payload size and FNV-1a checksum patched to match, so that the
// payload parser behind the checksum is fuzzed as well. Either must be rejected with
// ModelError, or give a valid model that builds a network and writes back to exactly
// the same bytes.
#include "fuzz_check.h"

#include <pcl_wgicp/core/model_io.h>

#include <cstring>
#include <vector>

namespace
{

void
parse(const std::uint8_t* data, std::size_t size)
{
  pcl_wgicp::core::Model model;
  try {
    model = pcl_wgicp::core::readModelFromBuffer(data, size, "<fuzz>");
  } catch (const pcl_wgicp::core::ModelError&) {
    return;
  }
  pcl_wgicp::core::validateModel(model, "<fuzz>");
  const auto network = pcl_wgicp::core::makeNetwork<float>(model);
  PCL_WGICP_FUZZ_CHECK(network.getParameters().size() == model.parameters.size());
  const std::vector<std::uint8_t> bytes = pcl_wgicp::core::writeModelToBuffer(model);
  PCL_WGICP_FUZZ_CHECK(bytes.size() == size
                       && std::memcmp(bytes.data(), data, size) == 0);
}

} // namespace

extern "C" int
LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size)
{
  parse(data, size);
  const std::size_t header = pcl_wgicp::core::kModelHeaderSize;
  if (size < header)
    return 0;
  std::vector<std::uint8_t> fixed(data, data + size);
  const std::uint64_t payload = size - header;
  const std::uint64_t checksum
      = pcl_wgicp::core::fnv1a64(fixed.data() + header, payload);
  for (int i = 0; i < 8; ++i) {
    fixed[16 + i] = static_cast<std::uint8_t>(payload >> (8 * i));
    fixed[24 + i] = static_cast<std::uint8_t>(checksum >> (8 * i));
  }
  parse(fixed.data(), fixed.size());
  return 0;
}
