/**
 * Degrees and radians: the one conversion every module uses.
 */
#pragma once

namespace pcl_wgicp
{
namespace core
{

/** \brief pi, to double precision. */
constexpr double kPi = 3.14159265358979323846;

/** \brief One degree, in radians. */
constexpr double kRadiansPerDegree = kPi / 180.0;

/** \brief Degrees -> radians. */
constexpr double
degToRad(double degrees)
{
  return degrees * (kPi / 180.0);
}

/** \brief Radians -> degrees. */
constexpr double
radToDeg(double radians)
{
  return radians * (180.0 / kPi);
}

} // namespace core
} // namespace pcl_wgicp
