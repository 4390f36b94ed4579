#include <pcl_wgicp/core/model_io.h>

#include <pcl_wgicp/common/little_endian.h>

#include "model_format.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <set>

namespace pcl_wgicp
{
namespace core
{

using namespace format;

namespace
{

/** Bounds-checked little-endian reader over the whole file; offsets are file offsets.
 */
class Reader
{
public:
  Reader(const std::uint8_t* data,
         std::size_t end,
         std::size_t pos,
         const std::string& source)
      : data_(data), end_(end), pos_(pos), source_(source)
  {
  }

  [[noreturn]] void fail(const std::string& reason, std::size_t offset) const
  {
    throw ModelError(source_, reason, static_cast<std::int64_t>(offset));
  }

  std::size_t position() const
  {
    return pos_;
  }

  std::size_t remaining() const
  {
    return end_ - pos_;
  }

  void need(std::size_t n, const std::string& what) const
  {
    if (remaining() < n)
      fail("payload ends inside " + what + " (needs " + std::to_string(n) + " bytes, "
               + std::to_string(remaining()) + " left)",
           pos_);
  }

  std::uint32_t u32(const std::string& what)
  {
    need(4, what);
    pos_ += 4;
    return common::loadU32(data_ + pos_ - 4);
  }

  std::uint64_t u64(const std::string& what)
  {
    need(8, what);
    pos_ += 8;
    return common::loadU64(data_ + pos_ - 8);
  }

  double f64(const std::string& what)
  {
    need(8, what);
    pos_ += 8;
    return common::loadF64(data_ + pos_ - 8);
  }

  /** A u32 that must lie in [lo, hi]. */
  std::uint32_t count(const std::string& what, std::uint32_t lo, std::uint32_t hi)
  {
    const std::size_t at = pos_;
    const std::uint32_t v = u32(what);
    if (v < lo || v > hi)
      fail(what + " is " + std::to_string(v) + ", expected "
               + (lo == hi
                      ? std::to_string(lo)
                      : "in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]"),
           at);
    return v;
  }

  std::string string(const std::string& what, std::uint32_t max_length)
  {
    const std::uint32_t n = count("length of " + what, 0, max_length);
    need(n, what);
    std::string s(reinterpret_cast<const char*>(data_ + pos_), n);
    pos_ += n;
    return s;
  }

private:
  const std::uint8_t* data_;
  std::size_t end_;
  std::size_t pos_;
  const std::string& source_;
};

} // namespace

Model
readModelFromBuffer(const std::uint8_t* data,
                    std::size_t size,
                    const std::string& source)
{
  const auto fail = [&](const std::string& why, std::size_t offset) {
    throw ModelError(source, why, static_cast<std::int64_t>(offset));
  };

  // Header.
  if (size >= sizeof kModelMagic
      && std::memcmp(data, kModelMagic, sizeof kModelMagic) != 0)
    fail("not a pcl_wgicp model file: magic bytes are "
             + printable(data, sizeof kModelMagic) + ", expected \"WGICPNET\"",
         0);
  if (size < kModelHeaderSize)
    fail("file is truncated: " + std::to_string(size) + " bytes, shorter than the "
             + std::to_string(kModelHeaderSize) + "-byte header",
         size);
  Reader header(data, kModelHeaderSize, 8, source);
  const std::uint32_t version = header.u32("version");
  if (version != kModelFormatVersion)
    fail("unsupported format version " + std::to_string(version)
             + " (this library reads version " + std::to_string(kModelFormatVersion)
             + ")",
         8);
  const std::uint32_t reserved = header.u32("reserved field");
  if (reserved != 0)
    fail("reserved header field is " + std::to_string(reserved) + ", expected 0", 12);
  const std::uint64_t payload = header.u64("payload size");
  const std::uint64_t checksum = header.u64("checksum");
  const std::uint64_t present = size - kModelHeaderSize;
  if (present < payload)
    fail("file is truncated: the header declares a " + std::to_string(payload)
             + "-byte payload but only " + std::to_string(present) + " bytes follow it",
         size);
  if (present > payload)
    fail(std::to_string(present - payload) + " unexpected bytes after the "
             + std::to_string(payload) + "-byte payload",
         kModelHeaderSize + payload);
  const std::uint64_t actual = fnv1a64(data + kModelHeaderSize, payload);
  if (actual != checksum)
    fail("checksum mismatch: the header says " + hex64(checksum)
             + ", the payload hashes to " + hex64(actual) + " (the file is corrupt)",
         24);

  // Payload. The checksum matched, so what follows only fails for a file written
  // wrongly (or forged), and each check still says exactly what is inconsistent.
  Reader r(data, size, kModelHeaderSize, source);
  Model model;
  NetworkArchitecture& arch = model.architecture;
  const std::size_t arch_offset = r.position();
  arch.input_dim = static_cast<int>(r.count("input size", 1, 1u << 16));
  arch.point_layers.resize(r.count("number of point layers", 1, kMaxLayers));
  for (auto& s : arch.point_layers)
    s = static_cast<int>(r.count("point layer size", 1, 1u << 16));
  arch.head_layers.resize(r.count("number of head layers", 1, kMaxLayers));
  for (auto& s : arch.head_layers)
    s = static_cast<int>(r.count("head layer size", 1, 1u << 16));
  r.count("hidden activation code (1 = LeakyReLU)",
          kActivationLeakyRelu,
          kActivationLeakyRelu);
  arch.leaky_slope = r.f64("LeakyReLU slope");
  r.count("pooling code (1 = max)", kPoolingMax, kPoolingMax);
  r.count("output activation code (1 = sigmoid)", kOutputSigmoid, kOutputSigmoid);
  const std::string arch_error = arch.validationError();
  if (!arch_error.empty())
    fail("invalid architecture: " + arch_error, arch_offset);

  const std::size_t feature_offset = r.position();
  const std::uint32_t d = r.u32("number of input features");
  if (d != static_cast<std::uint32_t>(arch.input_dim))
    fail(std::to_string(d) + " input features listed, the architecture has "
             + std::to_string(arch.input_dim) + " inputs",
         feature_offset);
  model.feature_mean.resize(d);
  model.feature_std.resize(d);
  std::set<std::string> seen;
  for (std::uint32_t i = 0; i < d; ++i) {
    const std::size_t at = r.position();
    const std::string name = r.string("feature name", kMaxNameLength);
    if (!validFeatureName(name))
      fail("feature name "
               + printable(reinterpret_cast<const std::uint8_t*>(name.data()),
                           name.size())
               + " is not 1-64 characters of [A-Za-z0-9_]",
           at);
    if (!seen.insert(name).second)
      fail("feature '" + name + "' appears twice", at);
    model.feature_names.push_back(name);
    const std::size_t mean_at = r.position();
    model.feature_mean(i) = r.f64("feature mean");
    if (!fitsFloat(model.feature_mean(i)))
      fail("mean of feature '" + name + "' is not finite in float", mean_at);
    const std::size_t std_at = r.position();
    model.feature_std(i) = r.f64("feature std");
    if (!validStd(model.feature_std(i)))
      fail("std of feature '" + name + "' is " + std::to_string(model.feature_std(i))
               + ", must be finite and positive (in [FLT_MIN, FLT_MAX])",
           std_at);
  }

  const std::size_t tensors_at = r.position();
  const std::uint32_t tensors = r.u32("number of tensors");
  if (tensors != static_cast<std::uint32_t>(2 * arch.numLayers()))
    fail(std::to_string(tensors) + " tensors, the architecture has "
             + std::to_string(2 * arch.numLayers())
             + " (a weight and a bias per layer)",
         tensors_at);
  model.parameters.resize(arch.numParameters());
  for (int l = 0; l < arch.numLayers(); ++l) {
    for (const bool is_weight : { true, false }) {
      const std::string expected = tensorName(arch, l, is_weight);
      const std::size_t name_at = r.position();
      const std::string name = r.string("tensor name", kMaxNameLength);
      if (name != expected)
        fail("tensor "
                 + printable(reinterpret_cast<const std::uint8_t*>(name.data()),
                             name.size())
                 + " found where '" + expected + "' belongs",
             name_at);
      r.count(
          "dtype code of '" + name + "' (1 = float64)", kDtypeFloat64, kDtypeFloat64);
      const std::uint32_t rows = static_cast<std::uint32_t>(arch.layerOutputSize(l));
      const std::uint32_t cols = static_cast<std::uint32_t>(arch.layerInputSize(l));
      const std::vector<std::uint32_t> want
          = is_weight ? std::vector<std::uint32_t>{ rows, cols }
                      : std::vector<std::uint32_t>{ rows };
      const std::size_t shape_at = r.position();
      const std::uint32_t rank = r.count("rank of '" + name + "'", 1, 4);
      std::vector<std::uint32_t> dims(rank);
      for (auto& v : dims)
        v = r.u32("shape of '" + name + "'");
      if (dims != want)
        fail("tensor '" + name + "' has shape " + shapeString(dims)
                 + ", the architecture needs " + shapeString(want),
             shape_at);
      double* out = model.parameters.data()
                    + (is_weight ? arch.weightOffset(l) : arch.biasOffset(l));
      r.need(8ull * rows * (is_weight ? cols : 1), "the values of '" + name + "'");
      for (std::uint32_t i = 0; i < rows; ++i)
        for (std::uint32_t j = 0; j < (is_weight ? cols : 1u); ++j) {
          const std::size_t at = r.position();
          const double v = r.f64("a value of '" + name + "'");
          if (!fitsFloat(v))
            fail("tensor '" + name + "' holds "
                     + (std::isnan(v)   ? "NaN"
                        : std::isinf(v) ? "an infinity"
                                        : "a value beyond float range")
                     + " at element "
                     + (is_weight ? shapeString({ i, j }) : shapeString({ i })),
                 at);
          out[i + static_cast<std::size_t>(j) * rows] = v; // column-major in memory
        }
    }
  }

  model.description = r.string("description", kMaxDescriptionLength);
  if (r.remaining() != 0)
    fail(std::to_string(r.remaining()) + " unread bytes at the end of the payload",
         r.position());
  return model;
}

Model
loadModel(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw ModelError(path,
                     std::string("cannot open for reading: ") + std::strerror(errno));
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
  if (in.bad())
    throw ModelError(path, "read error");
  return readModelFromBuffer(bytes.data(), bytes.size(), path);
}

} // namespace core
} // namespace pcl_wgicp
