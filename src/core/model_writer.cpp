#include <pcl_wgicp/core/model_io.h>

#include <pcl_wgicp/common/atomic_file.h>
#include <pcl_wgicp/common/little_endian.h>

#include "model_format.h"

namespace pcl_wgicp
{
namespace core
{

using namespace format;

namespace
{

/** The model file's writer: u32-length-prefixed strings on top of the common one. */
class Writer : public common::LittleEndianWriter
{
public:
  void string(const std::string& s)
  {
    u32(static_cast<std::uint32_t>(s.size()));
    raw(s);
  }
};

} // namespace

std::vector<std::uint8_t>
writeModelToBuffer(const Model& model)
{
  validateModel(model, "<writing>");
  const NetworkArchitecture& arch = model.architecture;
  Writer w;
  // Header; the payload size and checksum are patched in below.
  for (const char c : kModelMagic)
    w.bytes().push_back(static_cast<std::uint8_t>(c));
  w.u32(kModelFormatVersion);
  w.u32(0); // reserved
  w.u64(0); // payload size
  w.u64(0); // checksum

  // Architecture.
  w.u32(static_cast<std::uint32_t>(arch.input_dim));
  w.u32(static_cast<std::uint32_t>(arch.point_layers.size()));
  for (const int s : arch.point_layers)
    w.u32(static_cast<std::uint32_t>(s));
  w.u32(static_cast<std::uint32_t>(arch.head_layers.size()));
  for (const int s : arch.head_layers)
    w.u32(static_cast<std::uint32_t>(s));
  w.u32(kActivationLeakyRelu);
  w.f64(arch.leaky_slope);
  w.u32(kPoolingMax);
  w.u32(kOutputSigmoid);

  // Input features.
  w.u32(static_cast<std::uint32_t>(model.feature_names.size()));
  for (std::size_t i = 0; i < model.feature_names.size(); ++i) {
    w.string(model.feature_names[i]);
    w.f64(model.feature_mean(i));
    w.f64(model.feature_std(i));
  }

  // Tensors: per layer the weight [out, in] row-major, then the bias [out].
  w.u32(static_cast<std::uint32_t>(2 * arch.numLayers()));
  for (int l = 0; l < arch.numLayers(); ++l) {
    const int rows = arch.layerOutputSize(l);
    const int cols = arch.layerInputSize(l);
    const double* weight = model.parameters.data() + arch.weightOffset(l);
    w.string(tensorName(arch, l, true));
    w.u32(kDtypeFloat64);
    w.u32(2);
    w.u32(static_cast<std::uint32_t>(rows));
    w.u32(static_cast<std::uint32_t>(cols));
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c)
        w.f64(
            weight[r + static_cast<Eigen::Index>(c) * rows]); // column-major in memory
    const double* bias = model.parameters.data() + arch.biasOffset(l);
    w.string(tensorName(arch, l, false));
    w.u32(kDtypeFloat64);
    w.u32(1);
    w.u32(static_cast<std::uint32_t>(rows));
    for (int r = 0; r < rows; ++r)
      w.f64(bias[r]);
  }

  w.string(model.description);

  const std::uint64_t payload = w.bytes().size() - kModelHeaderSize;
  w.patchU64(16, payload);
  w.patchU64(24, fnv1a64(w.bytes().data() + kModelHeaderSize, payload));
  return std::move(w.bytes());
}

void
saveModel(const Model& model, const std::string& path)
{
  const std::vector<std::uint8_t> bytes = writeModelToBuffer(model);
  try {
    common::AtomicOutputFile file(path, true);
    file.stream().write(reinterpret_cast<const char*>(bytes.data()),
                        static_cast<std::streamsize>(bytes.size()));
    file.commit();
  } catch (const common::FileWriteError& e) {
    throw ModelError(path, e.reason());
  }
}

} // namespace core
} // namespace pcl_wgicp
