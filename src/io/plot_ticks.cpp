#include <pcl_wgicp/io/plot_ticks.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace pcl_wgicp
{
namespace io
{

namespace
{

/** 1, 2 or 5 times a power of ten, the nearest to raw (on a log scale, roughly). */
double
roundStep(double raw)
{
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  const double normalised = raw / magnitude;
  const double m = normalised < 1.5   ? 1.0
                   : normalised < 3.0 ? 2.0
                   : normalised < 7.0 ? 5.0
                                      : 10.0;
  return m * magnitude;
}

} // namespace

AxisTicks
computeTicks(double lo, double hi, int target)
{
  AxisTicks ticks;
  if (hi < lo)
    std::swap(lo, hi);
  const double span = hi - lo;
  if (!std::isfinite(span) || !(span > 0.0))
    return ticks;
  ticks.step = roundStep(span / std::max(target, 1));
  // Tolerances of a millionth of a step absorb the rounding of lo/step and of k*step.
  const double first = std::ceil(lo / ticks.step - 1e-6);
  const double last = std::floor(hi / ticks.step + 1e-6);
  for (double k = first; k <= last; k += 1.0) {
    const double v = k * ticks.step;
    ticks.values.push_back(std::abs(v) < 1e-9 * ticks.step ? 0.0 : v);
  }
  ticks.decimals
      = std::max(0, static_cast<int>(-std::floor(std::log10(ticks.step) + 1e-9)));
  return ticks;
}

std::string
formatTick(double value, int decimals)
{
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", std::clamp(decimals, 0, 12), value);
  std::string s = buffer;
  if (s.find_first_not_of("-0.") == std::string::npos && s[0] == '-')
    s.erase(0, 1);
  return s;
}

double
roundScaleLength(double max_length)
{
  if (!std::isfinite(max_length) || !(max_length > 0.0))
    return 0.0;
  const double magnitude = std::pow(10.0, std::floor(std::log10(max_length)));
  const double normalised = max_length / magnitude;
  const double m = normalised >= 5.0 ? 5.0 : normalised >= 2.0 ? 2.0 : 1.0;
  return m * magnitude;
}

} // namespace io
} // namespace pcl_wgicp
