#include <pcl_wgicp/core/model_io.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>

namespace pcl_wgicp
{
namespace core
{

namespace
{

// Codes stored in the architecture section (docs/MODEL_FORMAT.md).
constexpr std::uint32_t kActivationLeakyRelu = 1;
constexpr std::uint32_t kPoolingMax = 1;
constexpr std::uint32_t kOutputSigmoid = 1;
constexpr std::uint32_t kDtypeFloat64 = 1;

// Sanity limits: a corrupt count never turns into a huge allocation.
constexpr std::uint32_t kMaxLayers = 64;
constexpr std::uint32_t kMaxNameLength = 64;
constexpr std::uint32_t kMaxDescriptionLength = 1u << 20;

std::string
hex64(std::uint64_t v)
{
  std::ostringstream s;
  s << "0x" << std::hex << std::setw(16) << std::setfill('0') << v;
  return s.str();
}

/** Printable form of a few raw bytes. */
std::string
printable(const std::uint8_t* data, std::size_t n)
{
  std::ostringstream s;
  s << '"';
  for (std::size_t i = 0; i < n; ++i) {
    if (data[i] >= 0x20 && data[i] < 0x7f && data[i] != '"' && data[i] != '\\')
      s << static_cast<char>(data[i]);
    else
      s << "\\x" << std::hex << std::setw(2) << std::setfill('0')
        << static_cast<int>(data[i]) << std::dec;
  }
  s << '"';
  return s.str();
}

std::string
tensorName(const NetworkArchitecture& arch, int l, bool weight)
{
  const bool point = l < arch.numPointLayers();
  const int index = point ? l : l - arch.numPointLayers();
  return std::string(point ? "point." : "head.") + std::to_string(index)
         + (weight ? ".weight" : ".bias");
}

std::string
shapeString(const std::vector<std::uint32_t>& dims)
{
  std::string s = "[";
  for (std::size_t i = 0; i < dims.size(); ++i)
    s += (i ? ", " : "") + std::to_string(dims[i]);
  return s + "]";
}

// Networks also run in float: every stored value must survive the conversion (a std of 1e-300
// or a weight of 1e300 is finite in double but 0 or inf in float).
bool
fitsFloat(double v)
{
  return std::isfinite(v) && std::abs(v) <= std::numeric_limits<float>::max();
}

bool
validStd(double v)
{
  return fitsFloat(v) && v >= std::numeric_limits<float>::min();
}

bool
validFeatureName(const std::string& name)
{
  if (name.empty() || name.size() > kMaxNameLength)
    return false;
  for (const char c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_'))
      return false;
  return true;
}

/** Little-endian writer. */
class Writer
{
public:
  void u32(std::uint32_t v)
  {
    for (int i = 0; i < 4; ++i)
      bytes_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void u64(std::uint64_t v)
  {
    for (int i = 0; i < 8; ++i)
      bytes_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void f64(double v)
  {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    u64(bits);
  }
  void string(const std::string& s)
  {
    u32(static_cast<std::uint32_t>(s.size()));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
  }
  std::vector<std::uint8_t>& bytes()
  {
    return bytes_;
  }

private:
  std::vector<std::uint8_t> bytes_;
};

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
    std::uint32_t v = 0;
    for (int i = 0; i < 4; ++i)
      v |= static_cast<std::uint32_t>(data_[pos_ + i]) << (8 * i);
    pos_ += 4;
    return v;
  }

  std::uint64_t u64(const std::string& what)
  {
    need(8, what);
    std::uint64_t v = 0;
    for (int i = 0; i < 8; ++i)
      v |= static_cast<std::uint64_t>(data_[pos_ + i]) << (8 * i);
    pos_ += 8;
    return v;
  }

  double f64(const std::string& what)
  {
    const std::uint64_t bits = u64(what);
    double v;
    std::memcpy(&v, &bits, sizeof v);
    return v;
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

// ---------------------------------------------------------------- errors, checksum

ModelError::ModelError(const std::string& source,
                       const std::string& reason,
                       std::int64_t offset)
    : std::runtime_error("pcl_wgicp model '" + source + "': " + reason
                         + (offset >= 0
                                ? " (at byte offset " + std::to_string(offset) + ")"
                                : std::string())),
      source_(source), reason_(reason), offset_(offset)
{
}

std::uint64_t
fnv1a64(const std::uint8_t* data, std::size_t size)
{
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (std::size_t i = 0; i < size; ++i) {
    h ^= data[i];
    h *= 0x100000001b3ull;
  }
  return h;
}

void
validateModel(const Model& model, const std::string& source)
{
  const auto fail = [&](const std::string& why) { throw ModelError(source, why); };
  const std::string arch_error = model.architecture.validationError();
  if (!arch_error.empty())
    fail("invalid architecture: " + arch_error);
  const std::size_t d = static_cast<std::size_t>(model.architecture.input_dim);
  if (model.feature_names.size() != d)
    fail(std::to_string(model.feature_names.size()) + " feature names for "
         + std::to_string(d) + " inputs");
  std::set<std::string> seen;
  for (const auto& name : model.feature_names) {
    if (!validFeatureName(name))
      fail("feature name '" + name + "' is not 1-64 characters of [A-Za-z0-9_]");
    if (!seen.insert(name).second)
      fail("feature '" + name + "' appears twice");
  }
  if (static_cast<std::size_t>(model.feature_mean.size()) != d
      || static_cast<std::size_t>(model.feature_std.size()) != d)
    fail("standardisation statistics do not have one mean and std per input");
  for (std::size_t i = 0; i < d; ++i) {
    if (!fitsFloat(model.feature_mean(i)))
      fail("mean of feature '" + model.feature_names[i] + "' is not finite in float");
    if (!validStd(model.feature_std(i)))
      fail("std of feature '" + model.feature_names[i]
           + "' is not in [FLT_MIN, FLT_MAX]");
  }
  if (model.parameters.size() != model.architecture.numParameters())
    fail(std::to_string(model.parameters.size()) + " parameters, the architecture has "
         + std::to_string(model.architecture.numParameters()));
  for (Eigen::Index k = 0; k < model.parameters.size(); ++k)
    if (!fitsFloat(model.parameters(k)))
      fail("a parameter is NaN, infinite or beyond float range");
  if (model.description.size() > kMaxDescriptionLength)
    fail("description longer than 1 MiB");
}

// ---------------------------------------------------------------- write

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

  std::vector<std::uint8_t>& bytes = w.bytes();
  const std::uint64_t payload = bytes.size() - kModelHeaderSize;
  const std::uint64_t checksum = fnv1a64(bytes.data() + kModelHeaderSize, payload);
  for (int i = 0; i < 8; ++i) {
    bytes[16 + i] = static_cast<std::uint8_t>(payload >> (8 * i));
    bytes[24 + i] = static_cast<std::uint8_t>(checksum >> (8 * i));
  }
  return std::move(bytes);
}

void
saveModel(const Model& model, const std::string& path)
{
  const std::vector<std::uint8_t> bytes = writeModelToBuffer(model);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out)
      throw ModelError(
          path, "cannot open '" + tmp + "' for writing: " + std::strerror(errno));
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out)
      throw ModelError(path, "writing '" + tmp + "' failed");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw ModelError(path, "cannot move the written file into place: " + ec.message());
  }
}

// ---------------------------------------------------------------- read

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
                     + (std::isnan(v)      ? "NaN"
                        : std::isinf(v)    ? "an infinity"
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
