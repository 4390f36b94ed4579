/*
 * pcl_wgicp — colours of the plotting module: a colour-blind-safe palette for lines and
 * a viridis-like ramp for values.
 */
#pragma once

#include <cstddef>

namespace pcl_wgicp
{
namespace io
{

/** \brief An RGB colour, each channel in [0, 1]. */
struct Colour {
  double r = 0.0; ///< red
  double g = 0.0; ///< green
  double b = 0.0; ///< blue
};

/** \brief Black, the colour of axes, ticks and text. */
inline constexpr Colour kBlack{ 0.0, 0.0, 0.0 };

/** \brief A colour from 8-bit channels. */
Colour rgb(int r, int g, int b);

/** \brief The i-th line colour of a palette that colour-blind readers can tell apart
 * (blue, vermilion, bluish green, reddish purple, orange, sky blue, yellow, grey;
 * cycles). */
Colour paletteColour(std::size_t i);

/** \brief A viridis-like perceptually ordered ramp: t = 0 dark purple, 0.5 teal, 1
 * yellow. \param[in] t position in [0, 1] (clamped; NaN gives the colour of 0) */
Colour viridis(double t);

} // namespace io
} // namespace pcl_wgicp
