/**
 * The milliseconds a stage took, on the steady clock: the per-stage times of the
 * odometry, the mapper and the programs.
 */
#pragma once

#include <chrono>

namespace pcl_wgicp
{
namespace common
{

/** \brief The steady clock every stage time is read from. */
using Clock = std::chrono::steady_clock;

/** \brief Milliseconds from start to now. */
inline double
msSince(Clock::time_point start)
{
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

} // namespace common
} // namespace pcl_wgicp
