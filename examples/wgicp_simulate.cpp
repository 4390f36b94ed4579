/*
 * wgicp_simulate — write a simulated lidar sequence in KITTI layout, with exact poses.
 *
 *   wgicp_simulate -out sim00 -frames 100 -trajectory $DATA/kitti_odometry_poses/00.txt
 *
 * Output: sim00/velodyne/NNNNNN.bin (float32 x y z intensity),
 * sim00/labels/NNNNNN.label (uint8 per point: 0 static, 1 moving object),
 * sim00/poses.txt (pose of frame i in frame 0's lidar coordinates, exact),
 * sim00/times.txt.
 *
 * Like KITTI's raw scans, every scan is taken over one 0.1 s revolution while the car
 * moves (-sweep 0.1, the default): each point is in the sensor frame of its own time;
 * poses.txt holds the pose at mid-sweep, when the lidar faces forward, which
 * core::SweepMotion deskews to (wgicp_odometry deskews such scans by default).
 * -sweep 0 writes instantaneous scans (then run wgicp_odometry with -deskew off).
 * -traffic n adds n cars that drive with the ego car, ahead, behind and beside it,
 * 2-3 m apart.
 *
 *   wgicp_simulate -out raw00 -frames 100 -traffic 8
 */
#include "cli_args.h"

#include <pcl_wgicp/io/sequence.h>
#include <pcl_wgicp/sim/lidar_simulator.h>

#include <pcl/console/parse.h>
#include <pcl/console/print.h>

#include <omp.h>

#include <chrono>
#include <cstdio>
#include <exception>
#include <string>

namespace
{

void
printHelp(const char* program)
{
  std::printf(
      "Usage: %s -out <folder> [options]\n"
      "Simulates a street drive with an HDL-64E-like lidar and writes KITTI "
      "layout with exact poses.\n"
      "  -out <folder>          output folder (created)\n"
      "  -frames <n>            number of frames (default 100)\n"
      "  -trajectory <file>     ego motion from KITTI ground truth (camera "
      "frame, 12 numbers a line);\n"
      "                         default: a built-in smooth drive\n"
      "  -calib <file>          KITTI calib.txt for the camera->lidar "
      "conversion (default: KITTI 00's Tr,\n"
      "                         right for sequences 00-02)\n"
      "  -lidar_frame           the -trajectory file already holds lidar poses "
      "(no conversion)\n"
      "  -start <i>             first trajectory frame to use (default 0)\n"
      "  -seed <s>              scene and noise seed (default 1)\n"
      "  -azimuth_step <deg>    horizontal resolution (default 0.17; 0.5 or 1 "
      "for quick tests)\n"
      "  -max_range <m>         maximum range (default 100)\n"
      "  -noise <m>             range noise standard deviation (default 0.02)\n"
      "  -dropout <p>           return dropout probability (default 0.02)\n"
      "  -slope <s>             ground slope, rise per metre (default 0.02)\n"
      "  -static                no moving cars or pedestrians\n"
      "  -no_trees              no vegetation\n"
      "  -sweep <period s>      seconds per lidar revolution, motion-distorted "
      "scans as KITTI's raw\n"
      "                         ones (default 0.1); 0 = instantaneous scans; at "
      "most 0.1\n"
      "  -traffic <n>           n cars (0-100) moving with the ego car, ahead, "
      "behind and beside it\n"
      "                         at 2-3 m gaps, also with -static (default 0)\n"
      "  -threads <n>           OpenMP threads (default: all cores; output "
      "does not depend on it)\n"
      "  -h                     this help\n",
      program);
}

void
showProgress(std::size_t done, std::size_t total, double seconds)
{
  const int width = 40;
  const int filled = static_cast<int>(width * done / std::max<std::size_t>(total, 1));
  std::fprintf(stderr,
               "\r[%s%s] %zu/%zu frames, %.1f s",
               std::string(filled, '#').c_str(),
               std::string(width - filled, ' ').c_str(),
               done,
               total,
               seconds);
  if (done == total)
    std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

[[noreturn]] void
failWith(const std::string& message)
{
  std::fflush(stdout); // the error stays the last line on a shared terminal or pipe
  std::fprintf(stderr, "wgicp_simulate: %s\n", message.c_str());
  std::exit(1);
}

} // namespace

int
main(int argc, char** argv)
{
  if (pcl::console::find_switch(argc, argv, "-h")
      || pcl::console::find_switch(argc, argv, "--help")) {
    printHelp(argv[0]);
    return 0;
  }
  try {
    std::string out, trajectory, calib;
    int frames = 100, start = 0, seed = 1, threads = 0;
    pcl_wgicp::LidarSimulatorParameters params;
    if (cli::parseArgument(argc, argv, "-out", out) < 0 || out.empty())
      failWith("-out <folder> is required (see -h)");
    cli::parseArgument(argc, argv, "-frames", frames);
    cli::parseArgument(argc, argv, "-trajectory", trajectory);
    cli::parseArgument(argc, argv, "-calib", calib);
    cli::parseArgument(argc, argv, "-start", start);
    cli::parseArgument(argc, argv, "-seed", seed);
    cli::parseArgument(argc, argv, "-threads", threads);
    cli::parseArgument(argc, argv, "-azimuth_step", params.lidar.azimuth_step_deg);
    cli::parseArgument(argc, argv, "-max_range", params.lidar.max_range);
    cli::parseArgument(argc, argv, "-noise", params.lidar.range_noise_stddev);
    cli::parseArgument(argc, argv, "-dropout", params.lidar.dropout_probability);
    cli::parseArgument(argc, argv, "-slope", params.scene.ground_slope);
    params.sweep_period = 0.1; // raw spinning-lidar scans, as KITTI's
    cli::parseArgument(argc, argv, "-sweep", params.sweep_period);
    cli::parseArgument(argc, argv, "-traffic", params.scene.traffic_vehicles);
    params.scene.dynamic_objects = !pcl::console::find_switch(argc, argv, "-static");
    params.scene.vegetation = !pcl::console::find_switch(argc, argv, "-no_trees");
    params.seed = static_cast<std::uint64_t>(seed);
    if (frames < 1)
      failWith("-frames must be at least 1");
    if (start < 0)
      failWith("-start must not be negative");
    if (!(params.lidar.azimuth_step_deg >= 0.05
          && params.lidar.azimuth_step_deg <= 10.0))
      failWith("-azimuth_step must be between 0.05 and 10 degrees");
    if (!(params.lidar.max_range > 5.0 && params.lidar.max_range <= 300.0))
      failWith("-max_range must be between 5 and 300 m");
    if (!(params.lidar.range_noise_stddev >= 0.0
          && params.lidar.range_noise_stddev < 1.0))
      failWith("-noise must be in [0, 1) m");
    if (!(params.lidar.dropout_probability >= 0.0
          && params.lidar.dropout_probability < 1.0))
      failWith("-dropout must be in [0, 1)");
    if (!(std::abs(params.scene.ground_slope) <= 0.2))
      failWith("-slope must be within +-0.2");
    if (!(params.sweep_period >= 0.0
          && params.sweep_period <= 1.0 / params.frame_rate_hz))
      failWith("-sweep must be in [0, 0.1] s (at most one frame interval at 10 Hz)");
    if (params.scene.traffic_vehicles < 0 || params.scene.traffic_vehicles > 100)
      failWith("-traffic must be between 0 and 100 vehicles");
    if (threads < 0)
      failWith("-threads must not be negative");
    if (!calib.empty() && trajectory.empty())
      failWith("-calib converts -trajectory poses; give -trajectory too");
    if (threads > 0)
      omp_set_num_threads(threads);

    pcl_wgicp::PoseVector path;
    if (trajectory.empty()) {
      path = pcl_wgicp::LidarSimulator::builtinPath(static_cast<std::size_t>(frames));
      std::printf("ego motion: built-in smooth drive\n");
    } else {
      pcl_wgicp::PoseVector poses = pcl_wgicp::loadKittiPoses(trajectory);
      if (!pcl::console::find_switch(argc, argv, "-lidar_frame"))
        poses = pcl_wgicp::cameraToLidarPoses(
            poses,
            calib.empty() ? pcl_wgicp::kitti00VelodyneToCamera()
                          : pcl_wgicp::loadKittiCalibration(calib));
      if (static_cast<std::size_t>(start) + static_cast<std::size_t>(frames)
          > poses.size())
        failWith(trajectory + " has " + std::to_string(poses.size())
                 + " poses, fewer than -start " + std::to_string(start) + " + -frames "
                 + std::to_string(frames));
      path.assign(poses.begin() + start, poses.begin() + start + frames);
      std::printf("ego motion: %s frames %d..%d%s\n",
                  trajectory.c_str(),
                  start,
                  start + frames - 1,
                  calib.empty()
                          && !pcl::console::find_switch(argc, argv, "-lidar_frame")
                      ? " (camera->lidar with KITTI 00's Tr)"
                      : "");
    }

    const auto t0 = std::chrono::steady_clock::now();
    const pcl_wgicp::LidarSimulator simulator(path, params);
    char timing[64] = "instantaneous scans";
    if (params.sweep_period > 0.0)
      std::snprintf(timing, sizeof timing, "%g s sweeps", params.sweep_period);
    std::printf("scene: %zu static primitives, %zu moving objects (%d in traffic); "
                "lidar: %d beams x %d columns, %s\n",
                simulator.getNumStaticPrimitives(),
                simulator.getNumMovingObjects(),
                params.scene.traffic_vehicles,
                params.lidar.num_beams,
                params.lidar.numColumns(),
                timing);
    pcl_wgicp::writeSimulatedSequence(
        simulator, out, [&](std::size_t done, std::size_t total) {
          showProgress(
              done,
              total,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
                  .count());
        });
    std::printf("wrote %d frames to %s (velodyne/, labels/, poses.txt, times.txt)\n",
                frames,
                out.c_str());
    return 0;
  } catch (const std::exception& e) {
    failWith(e.what());
  }
}
