/*
 * pcl_wgicp — a tiny dependency-free PNG writer for the example programs' pictures.
 *
 * The image is written as 8-bit RGB, with stored (uncompressed) deflate blocks, so files are about
 * 3·width·height bytes. Good for diagnostics pictures, not for archiving.
 */
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace pcl_wgicp {
namespace io {

/** \brief Thrown when a PNG cannot be written; what() is one line that names the file. */
class PngError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

/** \brief Write an 8-bit RGB PNG.
  * \param[in] path   output file
  * \param[in] width  image width in pixels (> 0)
  * \param[in] height image height in pixels (> 0)
  * \param[in] rgb    row-major pixels, top row first, 3 bytes (R, G, B) a pixel: 3·width·height bytes
  * \throws PngError on a bad size, a wrong buffer length or a write error
  */
void
writeRgbPng(const std::string& path, int width, int height, const std::vector<std::uint8_t>& rgb);

} // namespace io
} // namespace pcl_wgicp
