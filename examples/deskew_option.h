// The programs' deskewing flag (wgicp_odometry, wgicp_mapping):
//   -deskew auto   (default) deskew when the first frame has a per-point time field
//                  (t, time, timestamp) or is a raw revolution of a spinning lidar
//                  (odometry::looksLikeSpinningSweep); with a time field the
//                  points' times come from it, else from their azimuths
//   -deskew on     always; `-deskew` alone means on
//   -deskew off    never; so does -no_deskew
#pragma once

#include "cli_args.h"

#include <pcl_wgicp/core/deskew.h>
#include <pcl_wgicp/io/pose_formats.h>
#include <pcl_wgicp/io/sequence.h>
#include <pcl_wgicp/odometry/odometry.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>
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

/** \brief A frame and its per-point times (seconds around the sweep's middle; null when
 * the file has no time field, or its times are all equal). */
struct TimedFrame {
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud;
  std::shared_ptr<const std::vector<float>> times;
  std::string time_field; ///< the field's name, empty without one
};

/** \brief Frame i of a sequence with its time field.
 * \throws std::runtime_error (one line) for times that do not span one sweep */
inline TimedFrame
loadTimedFrame(const pcl_wgicp::LidarSequence& sequence, std::size_t i)
{
  pcl_wgicp::io::PointTimes stamps;
  TimedFrame frame;
  frame.cloud = sequence.load(i, &stamps);
  frame.time_field = stamps.field;
  if (stamps.field.empty())
    return frame;
  try {
    std::vector<float> tau = pcl_wgicp::core::sweepTimesFromStamps(stamps.values);
    if (!tau.empty())
      frame.times = std::make_shared<const std::vector<float>>(std::move(tau));
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(sequence.getFramePaths()[i] + ": field '" + stamps.field
                             + "': " + e.what());
  }
  return frame;
}

/** \brief Whether to deskew a sequence whose first frame is `first`. */
inline bool
resolveDeskew(DeskewMode mode, const TimedFrame& first)
{
  if (mode == DeskewMode::automatic)
    return first.times || pcl_wgicp::odometry::looksLikeSpinningSweep(*first.cloud);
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
describeDeskew(DeskewMode mode, bool deskew, const TimedFrame& first)
{
  std::string what = deskew ? "deskewed" : "not deskewed";
  if (deskew)
    what += first.times ? " by the per-point time field '" + first.time_field + "'"
                        : " by azimuth, KITTI HDL-64E timing";
  if (mode != DeskewMode::automatic)
    return what;
  if (!deskew)
    return what + " (auto: not raw spinning-lidar sweeps)";
  return what
         + (first.times
                ? " (auto: -deskew off to turn it off)"
                : " (auto: raw spinning-lidar sweeps; -deskew off to turn it off)");
}

} // namespace cli
