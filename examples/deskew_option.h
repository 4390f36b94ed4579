// The programs' deskewing flag (wgicp_odometry, wgicp_mapping):
//   -deskew auto   (default) deskew when the sequence's first frame is a raw revolution
//                  of a spinning lidar (odometry::looksLikeSpinningSweep)
//   -deskew on     always; `-deskew` alone means on
//   -deskew off    never; so does -no_deskew
#pragma once

#include "cli_args.h"

#include <pcl_wgicp/io/pose_formats.h>
#include <pcl_wgicp/odometry/odometry.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

namespace cli
{

enum class DeskewMode { automatic, on, off };

inline DeskewMode
parseDeskew(int argc, char** argv)
{
  DeskewMode mode = DeskewMode::automatic;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "-no_deskew") == 0) {
      mode = DeskewMode::off;
      continue;
    }
    if (std::strcmp(argv[i], "-deskew") != 0)
      continue;
    const std::string value = i + 1 < argc ? argv[i + 1] : "";
    if (value == "auto")
      mode = DeskewMode::automatic;
    else if (value == "on")
      mode = DeskewMode::on;
    else if (value == "off")
      mode = DeskewMode::off;
    else if (value.empty() || value[0] == '-')
      mode = DeskewMode::on; // the switch form
    else
      badValue(argv, "-deskew", "must be auto, on or off, not '" + value + "'");
  }
  return mode;
}

/** \brief Whether to deskew a sequence whose first frame is `first`. */
template <typename PointT>
bool
resolveDeskew(DeskewMode mode, const pcl::PointCloud<PointT>& first)
{
  if (mode == DeskewMode::automatic)
    return pcl_wgicp::odometry::looksLikeSpinningSweep(first);
  return mode == DeskewMode::on;
}

/** \brief Seconds between frames: `given` when > 0, else the median interval of the
 * sequence's times.txt, else 0.1 s (a 10 Hz lidar). */
inline double
resolveFramePeriod(double given, const std::string& folder, std::size_t frames)
{
  if (given > 0.0)
    return given;
  const std::vector<double> times = pcl_wgicp::io::sequenceTimestamps(folder, frames);
  std::vector<double> dt;
  for (std::size_t i = 1; i < times.size(); ++i)
    dt.push_back(times[i] - times[i - 1]);
  if (dt.empty())
    return 0.1;
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  const double median = dt[dt.size() / 2];
  return median > 0.0 && std::isfinite(median) ? median : 0.1;
}

/** \brief How the report names the choice. */
inline std::string
describeDeskew(DeskewMode mode, bool deskew)
{
  const std::string what = deskew ? "deskewed" : "not deskewed";
  if (mode != DeskewMode::automatic)
    return what;
  return what
         + (deskew ? " (auto: raw spinning-lidar sweeps; -deskew off to turn it off)"
                   : " (auto: not raw spinning-lidar sweeps)");
}

} // namespace cli
