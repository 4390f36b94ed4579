/*
 * pcl_wgicp — axis ticks of the plotting module: round tick values (1, 2 or 5 times a
 * power of ten), their labels, and the length of a scale bar.
 */
#pragma once

#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace io
{

/** \brief Tick marks of one axis. */
struct AxisTicks {
  std::vector<double> values; ///< tick positions inside [lo, hi], ascending
  double step = 0.0; ///< distance between ticks: 1, 2 or 5 times a power of ten
  int decimals = 0;  ///< digits after the decimal point the labels need
};

/** \brief Round ticks covering [lo, hi].
 * \param[in] lo, hi the axis range (swapped when hi < lo; a zero or non-finite span
 * gives no ticks) \param[in] target about how many intervals are wanted (default 5; at
 * least 1)
 */
AxisTicks computeTicks(double lo, double hi, int target = 5);

/** \brief A tick label: the value with the given decimals ("-0" printed as "0"). */
std::string formatTick(double value, int decimals);

/** \brief The longest round length (1, 2 or 5 times a power of ten) not above
 * max_length; 0 for a non-positive or non-finite max_length. Used for scale bars. */
double roundScaleLength(double max_length);

} // namespace io
} // namespace pcl_wgicp
