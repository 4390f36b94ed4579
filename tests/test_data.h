// Locating the real lidar data used by tests (never copied into the project).
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

namespace pcl_wgicp_test
{

/** \brief Data folder: $PCL_WGICP_DATA_DIR if set, else the configured CMake cache
 * value. */
inline std::filesystem::path
dataDir()
{
  if (const char* env = std::getenv("PCL_WGICP_DATA_DIR"))
    return env;
  return PCL_WGICP_DATA_DIR;
}

/** \brief Full path of a file below the data folder. */
inline std::string
dataPath(const std::string& relative)
{
  return (dataDir() / relative).string();
}

} // namespace pcl_wgicp_test

/** Skip the current test, with the path it looked for, when a data file is absent. */
#define PCL_WGICP_REQUIRE_DATA(relative)                                               \
  do {                                                                                 \
    if (!std::filesystem::exists(pcl_wgicp_test::dataPath(relative)))                  \
      GTEST_SKIP() << "test data not found: " << pcl_wgicp_test::dataPath(relative)    \
                   << " (set PCL_WGICP_DATA_DIR or the CMake cache variable)";         \
  } while (0)
