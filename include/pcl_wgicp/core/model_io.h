/**
 * The weight-network model file: versioned, self-describing, checksummed.
 *
 * A file holds the architecture, the ordered list of input features with their
 * standardisation statistics, every tensor and a free-text description, behind a
 * 32-byte header with a magic number, the format version, the payload size and an
 * FNV-1a-64 checksum of the payload. docs/MODEL_FORMAT.md gives it byte by byte.
 *
 * Loading validates everything and reports any problem as one ModelError naming
 * the file, what is wrong and the byte offset: a truncated or corrupt file, a wrong
 * magic or version, tensors that do not match the architecture and non-finite
 * values are all rejected, never loaded as garbage.
 */
#pragma once

#include <pcl_wgicp/core/model.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

/** \brief The file-format version this library writes and reads. */
constexpr std::uint32_t kModelFormatVersion = 1;

/** \brief Size of the fixed header in bytes. */
constexpr std::size_t kModelHeaderSize = 32;

/** \brief The 8 magic bytes at the start of every model file. */
constexpr char kModelMagic[8] = { 'W', 'G', 'I', 'C', 'P', 'N', 'E', 'T' };

/** \brief The FNV-1a 64-bit hash used as the payload checksum. */
std::uint64_t fnv1a64(const std::uint8_t* data, std::size_t size);

/** \brief The model file's bytes (validates the model first). */
std::vector<std::uint8_t> writeModelToBuffer(const Model& model);

/** \brief Parse and validate model file bytes.
 * \param[in] data the bytes
 * \param[in] size their number
 * \param[in] source name used in error messages (default "<memory>")
 */
Model readModelFromBuffer(const std::uint8_t* data,
                          std::size_t size,
                          const std::string& source = "<memory>");

/** \brief Parse and validate model file bytes held in a vector. */
inline Model
readModelFromBuffer(const std::vector<std::uint8_t>& bytes,
                    const std::string& source = "<memory>")
{
  return readModelFromBuffer(bytes.data(), bytes.size(), source);
}

/** \brief Write a model file (through a temporary file renamed into place). */
void saveModel(const Model& model, const std::string& path);

/** \brief Read and validate a model file. */
Model loadModel(const std::string& path);

} // namespace core
} // namespace pcl_wgicp
