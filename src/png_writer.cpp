#include <pcl_wgicp/io/png_writer.h>

#include <algorithm>
#include <array>
#include <fstream>

namespace pcl_wgicp {
namespace io {

namespace {

void
appendBE(std::vector<std::uint8_t>& v, std::uint32_t x)
{
  for (int s = 24; s >= 0; s -= 8)
    v.push_back(static_cast<std::uint8_t>(x >> s));
}

std::uint32_t
crc32(const std::vector<std::uint8_t>& data)
{
  static const std::array<std::uint32_t, 256> table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t n = 0; n < 256; ++n) {
      std::uint32_t c = n;
      for (int k = 0; k < 8; ++k)
        c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[n] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (const std::uint8_t v : data)
    c = table[(c ^ v) & 0xff] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void
chunk(std::vector<std::uint8_t>& png, const char* type, const std::vector<std::uint8_t>& data)
{
  appendBE(png, static_cast<std::uint32_t>(data.size()));
  std::vector<std::uint8_t> typed(type, type + 4);
  typed.insert(typed.end(), data.begin(), data.end());
  png.insert(png.end(), typed.begin(), typed.end());
  appendBE(png, crc32(typed));
}

} // namespace

void
writeRgbPng(const std::string& path, int width, int height, const std::vector<std::uint8_t>& rgb)
{
  if (width <= 0 || height <= 0)
    throw PngError(path + ": bad image size " + std::to_string(width) + "x" + std::to_string(height));
  const std::size_t row = 3u * static_cast<std::size_t>(width);
  if (rgb.size() != row * static_cast<std::size_t>(height))
    throw PngError(path + ": pixel buffer holds " + std::to_string(rgb.size()) + " bytes, expected " +
                   std::to_string(row * static_cast<std::size_t>(height)));

  std::vector<std::uint8_t> raw; // filter byte 0 + one row
  raw.reserve((row + 1) * static_cast<std::size_t>(height));
  for (int y = 0; y < height; ++y) {
    raw.push_back(0);
    raw.insert(raw.end(), rgb.begin() + static_cast<std::ptrdiff_t>(row * y),
               rgb.begin() + static_cast<std::ptrdiff_t>(row * (y + 1)));
  }
  std::vector<std::uint8_t> z = {0x78, 0x01}; // zlib header, no compression
  for (std::size_t pos = 0; pos < raw.size(); pos += 65535) {
    const std::size_t n = std::min<std::size_t>(65535, raw.size() - pos);
    const bool last = pos + n >= raw.size();
    z.push_back(last ? 1 : 0);
    z.push_back(n & 0xff);
    z.push_back((n >> 8) & 0xff);
    z.push_back(~n & 0xff);
    z.push_back((~n >> 8) & 0xff);
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(pos),
             raw.begin() + static_cast<std::ptrdiff_t>(pos + n));
  }
  std::uint32_t a = 1, b = 0;
  for (const std::uint8_t v : raw) {
    a = (a + v) % 65521;
    b = (b + a) % 65521;
  }
  appendBE(z, (b << 16) | a);

  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::vector<std::uint8_t> header;
  appendBE(header, static_cast<std::uint32_t>(width));
  appendBE(header, static_cast<std::uint32_t>(height));
  header.insert(header.end(), {8, 2, 0, 0, 0}); // 8-bit RGB
  chunk(png, "IHDR", header);
  chunk(png, "IDAT", z);
  chunk(png, "IEND", {});
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  if (!out)
    throw PngError(path + ": write error");
}

} // namespace io
} // namespace pcl_wgicp
