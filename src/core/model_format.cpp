#include "model_format.h"

#include <limits>

#include <pcl_wgicp/core/model_io.h>

#include <cctype>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace pcl_wgicp
{
namespace core
{
namespace format
{

std::string
hex64(std::uint64_t v)
{
  std::ostringstream s;
  s << "0x" << std::hex << std::setw(16) << std::setfill('0') << v;
  return s.str();
}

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

} // namespace format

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

} // namespace core
} // namespace pcl_wgicp
