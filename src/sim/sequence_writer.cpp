#include <pcl_wgicp/common/atomic_file.h>
#include <pcl_wgicp/io/sequence.h>
#include <pcl_wgicp/sim/lidar_simulator.h>
#include <pcl_wgicp/sim/sequence_writer.h>

#include <cstdio>
#include <filesystem>
#include <ostream>

namespace pcl_wgicp
{
namespace sim
{

void
writeSimulatedSequence(const LidarSimulator& simulator,
                       const std::string& folder,
                       const std::function<void(std::size_t, std::size_t)>& progress)
{
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(folder) / "velodyne", ec);
  fs::create_directories(fs::path(folder) / "labels", ec);
  if (ec)
    throw SequenceError(folder + ": cannot create the output folders (" + ec.message()
                        + ")");
  saveKittiPoses((fs::path(folder) / "poses.txt").string(), simulator.getPoses());
  common::writeStreamAtomically<SequenceError>(
      (fs::path(folder) / "times.txt").string(), [&](std::ostream& out) {
        char line[32];
        for (std::size_t i = 0; i < simulator.size(); ++i) {
          std::snprintf(line, sizeof line, "%.6e\n", simulator.getFrameTime(i));
          out << line;
        }
      });
  for (std::size_t i = 0; i < simulator.size(); ++i) {
    const SimulatedFrame frame = simulator.simulateFrame(i);
    char name[32];
    std::snprintf(name, sizeof(name), "%06zu", i);
    saveKittiBin(
        (fs::path(folder) / "velodyne" / (std::string(name) + ".bin")).string(),
        *frame.cloud);
    const std::string label_path
        = (fs::path(folder) / "labels" / (std::string(name) + ".label")).string();
    common::writeStreamAtomically<SequenceError>(
        label_path,
        [&](std::ostream& out) {
          out.write(reinterpret_cast<const char*>(frame.labels.data()),
                    static_cast<std::streamsize>(frame.labels.size()));
        },
        true);
    if (progress)
      progress(i + 1, simulator.size());
  }
}

} // namespace sim
} // namespace pcl_wgicp
