// Built by scripts/check_install.sh with nothing but `pkg-config --cflags --libs
// pcl_wgicp`: writes and reads a TUM trajectory and prints where the shipped default
// model was found.
#include <pcl_wgicp/io/pose_formats.h>
#include <pcl_wgicp/model_path.h>

#include <cstdio>
#include <exception>

int
main(int argc, char** argv)
{
  try {
    const char* file = argc > 1 ? argv[1] : "pkgconfig_consumer.tum";
    pcl_wgicp::io::Poses poses(3, Eigen::Matrix4d::Identity());
    poses[2](0, 3) = 1.5;
    pcl_wgicp::io::saveTumPoses(
        file, poses, pcl_wgicp::io::uniformTimestamps(poses.size()));
    const pcl_wgicp::io::StampedPoses read = pcl_wgicp::io::loadTumPoses(file);
    std::printf("%s\n", pcl_wgicp::resolveModelPath().c_str());
    return read.poses.size() == 3 && read.poses[2](0, 3) == 1.5 ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pkgconfig_consumer: %s\n", e.what());
    return 1;
  }
}
