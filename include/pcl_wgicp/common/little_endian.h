/**
 * Little-endian bytes of the library's binary files (model files, training
 * checkpoints): fixed-width integers and IEEE floats appended to a byte vector, and
 * read back from one, the same on every host. The readers check the bounds
 * themselves (each with its own error messages) and decode with load*.
 */
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace common
{

/** \brief The unsigned 32-bit integer in the 4 bytes at p. */
inline std::uint32_t
loadU32(const std::uint8_t* p)
{
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i)
    v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}

/** \brief The unsigned 64-bit integer in the 8 bytes at p. */
inline std::uint64_t
loadU64(const std::uint8_t* p)
{
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i)
    v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}

/** \brief The float in the 4 bytes at p. */
inline float
loadF32(const std::uint8_t* p)
{
  const std::uint32_t bits = loadU32(p);
  float v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

/** \brief The double in the 8 bytes at p. */
inline double
loadF64(const std::uint8_t* p)
{
  const std::uint64_t bits = loadU64(p);
  double v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

/** \brief Appends values to a byte vector, least significant byte first. */
class LittleEndianWriter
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
  void f32(float v)
  {
    std::uint32_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    u32(bits);
  }
  void f64(double v)
  {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    u64(bits);
  }
  /** \brief The characters of s, without a length. */
  void raw(const std::string& s)
  {
    bytes_.insert(bytes_.end(), s.begin(), s.end());
  }
  /** \brief Overwrite 8 bytes at offset with v (a size or checksum patched in). */
  void patchU64(std::size_t offset, std::uint64_t v)
  {
    for (int i = 0; i < 8; ++i)
      bytes_[offset + i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  std::vector<std::uint8_t>& bytes()
  {
    return bytes_;
  }

private:
  std::vector<std::uint8_t> bytes_;
};

} // namespace common
} // namespace pcl_wgicp
