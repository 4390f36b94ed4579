/**
 * Little-endian bytes of the library's binary files (model files, training
 * checkpoints): fixed-width integers and IEEE floats appended to a byte vector, and
 * read back from one, the same on every host. The readers check the bounds
 * themselves (each with its own error messages) and decode with load*.
 */
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace common
{

/** \brief The unsigned integer of type U in the sizeof(U) bytes at p. */
template <typename U>
inline U
loadUnsigned(const std::uint8_t* p)
{
  U v = 0;
  for (std::size_t i = 0; i < sizeof(U); ++i)
    v |= static_cast<U>(static_cast<U>(p[i]) << (8 * i));
  return v;
}

/** \brief The object representation of from as a To of the same size. */
template <typename To, typename From>
inline To
bitCast(const From& from)
{
  static_assert(sizeof(To) == sizeof(From), "bitCast: sizes differ");
  To to;
  std::memcpy(&to, &from, sizeof to);
  return to;
}

/** \brief The unsigned 32-bit integer in the 4 bytes at p. */
inline std::uint32_t
loadU32(const std::uint8_t* p)
{
  return loadUnsigned<std::uint32_t>(p);
}

/** \brief The unsigned 64-bit integer in the 8 bytes at p. */
inline std::uint64_t
loadU64(const std::uint8_t* p)
{
  return loadUnsigned<std::uint64_t>(p);
}

/** \brief The float in the 4 bytes at p. */
inline float
loadF32(const std::uint8_t* p)
{
  return bitCast<float>(loadU32(p));
}

/** \brief The double in the 8 bytes at p. */
inline double
loadF64(const std::uint8_t* p)
{
  return bitCast<double>(loadU64(p));
}

/** \brief Appends values to a byte vector, least significant byte first. */
class LittleEndianWriter
{
public:
  void u32(std::uint32_t v)
  {
    appendUnsigned(v);
  }
  void u64(std::uint64_t v)
  {
    appendUnsigned(v);
  }
  void f32(float v)
  {
    u32(bitCast<std::uint32_t>(v));
  }
  void f64(double v)
  {
    u64(bitCast<std::uint64_t>(v));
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
  template <typename U> void appendUnsigned(U v)
  {
    for (std::size_t i = 0; i < sizeof(U); ++i)
      bytes_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }

  std::vector<std::uint8_t> bytes_;
};

} // namespace common
} // namespace pcl_wgicp
