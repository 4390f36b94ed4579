/*
 * pcl_wgicp — writing a simulated sequence to disk in the KITTI layout.
 */
#pragma once

#include <cstddef>
#include <functional>
#include <string>

namespace pcl_wgicp
{
namespace sim
{

class LidarSimulator;

/** \brief Simulate every frame and write the KITTI layout into folder:
 * velodyne/NNNNNN.bin, labels/NNNNNN.label (one uint8 a point, 0 static / 1 dynamic, in
 * the .bin's order), poses.txt (exact, frame 0's lidar coordinates) and times.txt
 * (seconds). \param[in] progress called after each frame with (frames done, total), may
 * be empty \throws SequenceError when a file cannot be written
 */
void
writeSimulatedSequence(const LidarSimulator& simulator,
                       const std::string& folder,
                       const std::function<void(std::size_t, std::size_t)>& progress
                       = {});

} // namespace sim
} // namespace pcl_wgicp
