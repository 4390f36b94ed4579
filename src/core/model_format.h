// Private to the model reader and writer: the codes and limits of the file format
// (docs/MODEL_FORMAT.md) and the helpers both sides use for names and messages.
#pragma once

#include <pcl_wgicp/core/network_architecture.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace core
{
namespace format
{

// Codes stored in the architecture section (docs/MODEL_FORMAT.md).
inline constexpr std::uint32_t kActivationLeakyRelu = 1;
inline constexpr std::uint32_t kPoolingMax = 1;
inline constexpr std::uint32_t kOutputSigmoid = 1;
inline constexpr std::uint32_t kDtypeFloat64 = 1;

// Sanity limits: a corrupt count never turns into a huge allocation.
inline constexpr std::uint32_t kMaxLayers = 64;
inline constexpr std::uint32_t kMaxNameLength = 64;
inline constexpr std::uint32_t kMaxDescriptionLength = 1u << 20;

/** "0x" and 16 hex digits. */
std::string hex64(std::uint64_t v);

/** Printable form of a few raw bytes. */
std::string printable(const std::uint8_t* data, std::size_t n);

/** The stored name of layer l's weight or bias, e.g. "point.0.weight". */
std::string tensorName(const NetworkArchitecture& arch, int l, bool weight);

/** "[a, b]". */
std::string shapeString(const std::vector<std::uint32_t>& dims);

/** 1-64 characters of [A-Za-z0-9_]. */
bool validFeatureName(const std::string& name);

/** Finite and within float range: networks also run in float, so every stored value
 * must survive the conversion (1e300 is finite in double but infinite in float). */
bool fitsFloat(double v);

/** A usable standard deviation: fits float and is at least FLT_MIN (not 0 in float). */
bool validStd(double v);

} // namespace format
} // namespace core
} // namespace pcl_wgicp
