#include <pcl_wgicp/io/plot_colour.h>

#include <algorithm>
#include <array>
#include <cmath>

namespace pcl_wgicp
{
namespace io
{

Colour
rgb(int r, int g, int b)
{
  return { r / 255.0, g / 255.0, b / 255.0 };
}

Colour
paletteColour(std::size_t i)
{
  // Okabe & Ito's colour-blind-safe set, darkest and most distinct first.
  static const std::array<Colour, 8> palette{ rgb(0, 114, 178),  rgb(213, 94, 0),
                                              rgb(0, 158, 115),  rgb(204, 121, 167),
                                              rgb(230, 159, 0),  rgb(86, 180, 233),
                                              rgb(240, 228, 66), rgb(110, 110, 110) };
  return palette[i % palette.size()];
}

Colour
viridis(double t)
{
  // Nine samples of the viridis map, linearly interpolated.
  static const std::array<std::array<int, 3>, 9> stops{ { { 68, 1, 84 },
                                                          { 71, 45, 123 },
                                                          { 59, 82, 139 },
                                                          { 44, 114, 142 },
                                                          { 33, 145, 140 },
                                                          { 40, 174, 128 },
                                                          { 94, 201, 98 },
                                                          { 170, 220, 50 },
                                                          { 253, 231, 37 } } };
  if (!std::isfinite(t))
    t = 0.0;
  const double s = std::clamp(t, 0.0, 1.0) * (stops.size() - 1);
  const std::size_t i
      = std::min<std::size_t>(stops.size() - 2, static_cast<std::size_t>(s));
  const double f = s - static_cast<double>(i);
  Colour c;
  c.r = ((1.0 - f) * stops[i][0] + f * stops[i + 1][0]) / 255.0;
  c.g = ((1.0 - f) * stops[i][1] + f * stops[i + 1][1]) / 255.0;
  c.b = ((1.0 - f) * stops[i][2] + f * stops[i + 1][2]) / 255.0;
  return c;
}

} // namespace io
} // namespace pcl_wgicp
