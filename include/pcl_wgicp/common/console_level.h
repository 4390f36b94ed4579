/**
 * A scoped change of PCL's console verbosity: the previous level comes back on every
 * exit path (return, exception), so a module that silences PCL's own messages while it
 * reports its own can never leave the process silenced.
 */
#pragma once

#include <pcl/console/print.h>

namespace pcl_wgicp
{
namespace common
{

/** \brief Sets PCL's console verbosity for the lifetime of the object. */
class ScopedConsoleLevel
{
public:
  /** \param[in] level the verbosity while the guard lives, e.g. pcl::console::L_ALWAYS
   */
  explicit ScopedConsoleLevel(pcl::console::VERBOSITY_LEVEL level)
      : previous_(pcl::console::getVerbosityLevel())
  {
    pcl::console::setVerbosityLevel(level);
  }

  ~ScopedConsoleLevel()
  {
    pcl::console::setVerbosityLevel(previous_);
  }

  ScopedConsoleLevel(const ScopedConsoleLevel&) = delete;
  ScopedConsoleLevel& operator=(const ScopedConsoleLevel&) = delete;

private:
  pcl::console::VERBOSITY_LEVEL previous_;
};

} // namespace common
} // namespace pcl_wgicp
