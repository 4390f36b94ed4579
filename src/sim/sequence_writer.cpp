#include <pcl_wgicp/io/sequence.h>
#include <pcl_wgicp/sim/lidar_simulator.h>
#include <pcl_wgicp/sim/sequence_writer.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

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
  {
    const std::string path = (fs::path(folder) / "times.txt").string();
    std::FILE* file = std::fopen(path.c_str(), "w");
    if (!file)
      throw SequenceError(path + ": cannot open for writing");
    for (std::size_t i = 0; i < simulator.size(); ++i)
      std::fprintf(file, "%.6e\n", simulator.getFrameTime(i));
    if (std::fclose(file) != 0)
      throw SequenceError(path + ": write error");
  }
  for (std::size_t i = 0; i < simulator.size(); ++i) {
    const SimulatedFrame frame = simulator.simulateFrame(i);
    char name[32];
    std::snprintf(name, sizeof(name), "%06zu", i);
    saveKittiBin(
        (fs::path(folder) / "velodyne" / (std::string(name) + ".bin")).string(),
        *frame.cloud);
    const std::string label_path
        = (fs::path(folder) / "labels" / (std::string(name) + ".label")).string();
    std::ofstream labels(label_path, std::ios::binary | std::ios::trunc);
    labels.write(reinterpret_cast<const char*>(frame.labels.data()),
                 static_cast<std::streamsize>(frame.labels.size()));
    if (!labels)
      throw SequenceError(label_path + ": write error");
    if (progress)
      progress(i + 1, simulator.size());
  }
}

} // namespace sim
} // namespace pcl_wgicp
