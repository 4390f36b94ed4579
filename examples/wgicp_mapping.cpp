/*
 * wgicp_mapping — lidar mapping with loop closure: scan-to-map odometry with the
 * weighted GICP, Scan Context loop candidates verified by registration, a pose graph
 * solved with Ceres, and a voxelised global map.
 *
 *   wgicp_mapping <sequence folder> -out run [-voxel 0.5] [-model <file|name>]
 *                 [-rejection 0.25] [-poses reference.txt] [-no_loops]
 *
 * Writes to -out: poses.txt (KITTI, after loop closure), poses.tum, odometry_poses.txt
 * (before loop closure), loops.csv (every verified candidate), map.pcd (voxel
 * centroids with intensity and, with -model, the mean weight), map.png (the map from
 * above with the trajectories and the accepted loops) and report.txt (what is
 * printed).
 */
#include "cli_args.h"
#include "deskew_option.h"
#include "reference_poses.h"

#include <pcl_wgicp/common/atomic_file.h>
#include <pcl_wgicp/eval/odometry_metrics.h>
#include <pcl_wgicp/io/plot_figure.h>
#include <pcl_wgicp/io/plot_xy.h>
#include <pcl_wgicp/io/pose_formats.h>
#include <pcl_wgicp/io/sequence.h>
#include <pcl_wgicp/mapping/mapper.h>

#include <pcl/console/parse.h>
#include <pcl/io/pcd_io.h>

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace
{

[[noreturn]] void
failWith(const std::string& message)
{
  std::fflush(stdout);
  std::fprintf(stderr, "wgicp_mapping: %s\n", message.c_str());
  std::exit(1);
}

void
printHelp(const char* program)
{
  std::printf(
      "Usage: %s <sequence folder> -out <folder> [options]\n"
      "Scan-to-map odometry, loop closure and a global map with "
      "pcl_wgicp::WeightedGeneralizedIterativeClosestPoint.\n"
      "  <sequence folder>      PCD files (sorted by name) or a KITTI velodyne/ "
      "folder of .bin scans\n"
      "  -out <folder>          output folder (created)\n"
      "  -voxel <m>             voxel size of the scans (default 0.5)\n"
      "  -map_voxel <m>         voxel size of the written map (default 0.5)\n"
      "  -model <file|name>     weight the points with this weight-network model\n"
      "  -rejection <r>         drop the fraction r of lowest-weighted points (needs "
      "-model; default 0)\n"
      "  -max_corr <m>          maximum correspondence distance (default 1.5)\n"
      "  -keyframes <n>         keyframes in the local map; 0 = frame-to-frame "
      "(default 10)\n"
      "  -keyframe_distance <m> a new keyframe after this distance (default 1)\n"
      "  -keyframe_angle <deg>  ... or this rotation (default 10)\n"
      "  -deskew <auto|on|off>  motion-compensate raw spinning-lidar scans (by a PCD "
      "time field t/time/\n"
      "                         timestamp, else KITTI HDL-64E timing from the "
      "azimuth); auto (default):\n"
      "                         when the first frame has a time field or is a full "
      "raw sweep; -no_deskew = off\n"
      "  -frame_period <s>      seconds between frames, for deskewing (default: from "
      "times.txt, else 0.1)\n"
      "  -deskew_passes <n>     1, or 2: deskew again with each frame's own registered "
      "motion (default 1)\n"
      "  -no_loops              no loop closure\n"
      "  -loop_distance <d>     Scan Context distance of loop candidates (default "
      "0.3)\n"
      "  -loop_overlap <f>      minimum inlier fraction of a loop (default 0.6)\n"
      "  -loop_separation <n>   minimum frames between the two ends of a loop "
      "(default 50)\n"
      "  -information_scale <s> edge information = s × the registration's Hessian "
      "(default 0.1)\n"
      "  -robust_scale <s>      Cauchy scale of loop edges, whitened (default 1)\n"
      "  -poses <file>          reference poses (KITTI format, lidar coordinates); "
      "default:\n"
      "                         poses.txt or poses_reference.txt beside the frames\n"
      "  -max_frames <n>        use only the first n frames\n"
      "  -threads <n>           threads (default: all cores)\n"
      "  -h                     this help\n",
      program);
}

/** Prints to stdout and keeps a copy for report.txt. */
class Report
{
public:
  void print(const char* format, ...) __attribute__((format(printf, 2, 3)))
  {
    char buffer[1024];
    va_list args;
    va_start(args, format);
    std::vsnprintf(buffer, sizeof(buffer), format, args);
    va_end(args);
    std::fputs(buffer, stdout);
    text_ += buffer;
  }
  const std::string& text() const
  {
    return text_;
  }

private:
  std::string text_;
};

void
showProgress(std::size_t done,
             std::size_t total,
             double ms_per_frame,
             std::size_t loops)
{
  const int width = 40;
  const int filled = static_cast<int>(width * done / std::max<std::size_t>(total, 1));
  std::fprintf(stderr,
               "\r[%s%s] %zu/%zu frames, %.0f ms/frame, %zu loops ",
               std::string(filled, '#').c_str(),
               std::string(width - filled, ' ').c_str(),
               done,
               total,
               ms_per_frame,
               loops);
  if (done == total)
    std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

/** map.png: the map's points from above (grey: above the ground, within 40 m of the
 * trajectory), the trajectories and the accepted loops; with reference poses, a second
 * panel with each frame's position error against the distance travelled, before and
 * after loop closure. */
void
drawMap(const std::string& path,
        const pcl_wgicp::mapping::Mapper::MapCloud& map,
        const pcl_wgicp::PoseVector& before,
        const pcl_wgicp::PoseVector& after,
        const pcl_wgicp::PoseVector* reference,
        const std::vector<pcl_wgicp::mapping::LoopRecord>& loops)
{
  namespace plot = pcl_wgicp::io;
  plot::XyPlot top;
  top.setLabels("Map and trajectories, top view", "x (m)", "y (m)");
  top.setEqualAspect(true, "m");
  // The map: points higher than 1.2 m below the sensor of the nearest frame (walls,
  // poles, cars; not the road) within 40 m of the trajectory, at most 120 000, evenly
  // thinned.
  const double cell = 10.0;
  std::unordered_map<long long, double> near; // 10 m cell -> lowest allowed z
  auto cellKey = [cell](double x, double y) {
    return (static_cast<long long>(std::floor(x / cell)) << 32)
           ^ (static_cast<long long>(std::floor(y / cell)) & 0xffffffffLL);
  };
  for (const Eigen::Matrix4d& T : after)
    for (int dx = -4; dx <= 4; ++dx)
      for (int dy = -4; dy <= 4; ++dy) {
        const long long key = cellKey(T(0, 3) + dx * cell, T(1, 3) + dy * cell);
        const double floor_z = T(2, 3) - 1.2;
        auto it = near.find(key);
        if (it == near.end())
          near.emplace(key, floor_z);
        else
          it->second = std::min(it->second, floor_z);
      }
  plot::PlotSeries points{
    "map (above the ground)", {}, {}, plot::Colour{ 0.35, 0.35, 0.35 }, 0.0
  };
  points.marker_radius = 0.7;
  std::vector<std::size_t> kept;
  for (std::size_t i = 0; i < map.size(); ++i) {
    const auto it = near.find(cellKey(map[i].x, map[i].y));
    if (it != near.end() && map[i].z > it->second)
      kept.push_back(i);
  }
  const std::size_t stride = std::max<std::size_t>(1, kept.size() / 120000);
  for (std::size_t j = 0; j < kept.size(); j += stride) {
    points.x.push_back(map[kept[j]].x);
    points.y.push_back(map[kept[j]].y);
  }
  top.addSeries(points);
  auto series = [](const std::string& name,
                   const pcl_wgicp::PoseVector& poses,
                   const plot::Colour& c,
                   double w) {
    plot::PlotSeries s{ name, {}, {}, c, w };
    for (const Eigen::Matrix4d& T : poses)
      s.x.push_back(T(0, 3)), s.y.push_back(T(1, 3));
    return s;
  };
  if (reference)
    top.addSeries(series("reference", *reference, plot::Colour{ 0.0, 0.0, 0.0 }, 4.0));
  plot::PlotSeries odometry
      = series("before loop closure", before, plot::Colour{ 0.85, 0.33, 0.10 }, 1.8);
  odometry.dashed = true;
  top.addSeries(odometry);
  top.addSeries(
      series("after loop closure", after, plot::Colour{ 0.0, 0.45, 0.74 }, 2.2));
  // Accepted loops: a line between the two ends, after loop closure.
  bool first = true;
  for (const auto& loop : loops) {
    if (!loop.accepted || loop.query >= after.size() || loop.match >= after.size())
      continue;
    plot::PlotSeries edge{ first ? "accepted loops" : "",
                           { after[loop.match](0, 3), after[loop.query](0, 3) },
                           { after[loop.match](1, 3), after[loop.query](1, 3) },
                           plot::Colour{ 0.47, 0.67, 0.19 },
                           1.2 };
    edge.marker_radius = 2.0;
    top.addSeries(edge);
    first = false;
  }
  top.addMarker(0.0, 0.0, "start");
  if (!reference) {
    top.save(path, 1000, 860);
    return;
  }
  plot::XyPlot error;
  error.setLabels("Position error per frame", "distance travelled (m)", "error (m)");
  error.setIncludeZeroY(true);
  const std::vector<float> travelled = pcl_wgicp::trajectoryDistances(*reference);
  const std::vector<double> distance(travelled.begin(), travelled.end());
  auto errors = [&](const std::string& name,
                    const pcl_wgicp::PoseVector& poses,
                    const plot::Colour& c,
                    bool dashed) {
    plot::PlotSeries s{ name, distance, {}, c, 1.8 };
    s.dashed = dashed;
    for (std::size_t i = 0; i < poses.size() && i < reference->size(); ++i)
      s.y.push_back(
          (poses[i].topRightCorner<3, 1>() - (*reference)[i].topRightCorner<3, 1>())
              .norm());
    s.x.resize(s.y.size());
    return s;
  };
  error.addSeries(
      errors("before loop closure", before, plot::Colour{ 0.85, 0.33, 0.10 }, true));
  error.addSeries(
      errors("after loop closure", after, plot::Colour{ 0.0, 0.45, 0.74 }, false));
  plot::saveFigure(path, { &top, &error }, { 1000, 640 }, 860);
}

} // namespace

int
main(int argc, char** argv)
{
  try {
    if (argc < 2 || pcl::console::find_switch(argc, argv, "-h")
        || pcl::console::find_switch(argc, argv, "--help")) {
      printHelp(argv[0]);
      return argc < 2 ? 1 : 0;
    }
    const std::string folder = argv[1];
    std::string out, model, poses_path;
    pcl::console::parse_argument(argc, argv, "-out", out);
    pcl::console::parse_argument(argc, argv, "-model", model);
    pcl::console::parse_argument(argc, argv, "-poses", poses_path);
    if (out.empty())
      failWith("give an output folder with -out");
    pcl_wgicp::mapping::MappingOptions options;
    auto& o = options.odometry;
    double map_voxel = 0.5, keyframe_angle = o.keyframe_angle_deg;
    int max_frames = 0, threads = 0, keyframes = o.local_map_keyframes;
    int separation = static_cast<int>(options.loops.min_frame_separation);
    cli::parseArgument(argc, argv, "-voxel", o.voxel_size);
    cli::parseArgument(argc, argv, "-map_voxel", map_voxel);
    cli::parseArgument(argc, argv, "-rejection", o.rejection_ratio);
    cli::parseArgument(argc, argv, "-max_corr", o.max_correspondence_distance);
    cli::parseArgument(argc, argv, "-keyframes", keyframes);
    cli::parseArgument(argc, argv, "-keyframe_distance", o.keyframe_distance);
    cli::parseArgument(argc, argv, "-keyframe_angle", keyframe_angle);
    cli::parseArgument(
        argc, argv, "-loop_distance", options.loops.max_descriptor_distance);
    cli::parseArgument(argc, argv, "-loop_overlap", options.loops.min_overlap);
    cli::parseArgument(argc, argv, "-loop_separation", separation);
    cli::parseArgument(argc, argv, "-information_scale", options.information_scale);
    cli::parseArgument(argc, argv, "-robust_scale", options.robust_scale);
    cli::parseArgument(argc, argv, "-max_frames", max_frames);
    cli::parseArgument(argc, argv, "-threads", threads);
    double frame_period = 0.0;
    cli::parseArgument(argc, argv, "-frame_period", frame_period);
    cli::parseArgument(argc, argv, "-deskew_passes", o.deskew_passes);
    if (o.deskew_passes < 1 || o.deskew_passes > 2)
      failWith("-deskew_passes must be 1 or 2");
    const cli::DeskewMode deskew_mode = cli::parseDeskew(argc, argv);
    if (!(map_voxel > 0.0))
      failWith("-map_voxel must be > 0");
    if (max_frames < 0 || threads < 0 || keyframes < 0 || separation < 1)
      failWith("-max_frames, -threads and -keyframes must be >= 0, -loop_separation "
               ">= 1");
    if (o.rejection_ratio > 0.0 && model.empty())
      failWith("-rejection needs -model (weights to reject by)");
    o.model = model;
    o.threads = threads;
    o.local_map_keyframes = keyframes;
    o.keyframe_angle_deg = keyframe_angle;
    if (keyframes == 0) // frame-to-frame: every frame is a pose-graph node
      o.keyframe_distance = 0.0;
    options.loops.enabled = !pcl::console::find_switch(argc, argv, "-no_loops");
    options.loops.min_frame_separation = static_cast<std::size_t>(separation);
    if (threads > 0)
      omp_set_num_threads(threads);

    const pcl_wgicp::LidarSequence sequence(folder);
    std::size_t n = sequence.size();
    if (max_frames > 0)
      n = std::min<std::size_t>(n, static_cast<std::size_t>(max_frames));
    if (n < 2)
      failWith(sequence.getFolder() + " has fewer than 2 frames");
    if (frame_period < 0.0 || !std::isfinite(frame_period))
      failWith("-frame_period must be > 0");
    o.frame_period = cli::resolveFramePeriod(frame_period, sequence.getFolder(), n);
    const cli::TimedFrame first_frame = cli::loadTimedFrame(sequence, 0);
    o.deskew = cli::resolveDeskew(deskew_mode, first_frame);
    poses_path = cli::findReferencePoses(poses_path, folder, sequence.getFolder());
    std::unique_ptr<pcl_wgicp::PoseVector> reference;
    if (!poses_path.empty())
      reference.reset(
          new pcl_wgicp::PoseVector(cli::loadReferencePoses(poses_path, n)));

    pcl_wgicp::mapping::Mapper mapper(options);
    Report report;
    report.print("sequence: %s (%zu of %zu frames)\n",
                 sequence.getFolder().c_str(),
                 n,
                 sequence.size());
    report.print("reference poses: %s\n",
                 poses_path.empty() ? "none" : poses_path.c_str());
    report.print(
        "voxel %.2f m, %s, %s, keyframes %d (every %.1f m / %.0f deg), loops "
        "%s, %s\n",
        o.voxel_size,
        (cli::describeDeskew(deskew_mode, o.deskew, first_frame)
         + (o.deskew ? ", frames " + std::to_string(o.frame_period) + " s apart" : ""))
            .c_str(),
        keyframes > 0 ? "scan-to-map" : "frame-to-frame",
        keyframes,
        o.keyframe_distance,
        o.keyframe_angle_deg,
        options.loops.enabled ? "on" : "off",
        model.empty()
            ? "no weights"
            : ("model " + model + ", rejection " + std::to_string(o.rejection_ratio))
                  .c_str());

    double ms_load = 0.0;
    const auto start = Clock::now();
    for (std::size_t i = 0; i < n; ++i) {
      const auto t = Clock::now();
      const cli::TimedFrame frame
          = i == 0 ? first_frame : cli::loadTimedFrame(sequence, i);
      ms_load += std::chrono::duration<double, std::milli>(Clock::now() - t).count();
      try {
        mapper.addFrame(frame.cloud, frame.times);
      } catch (const pcl_wgicp::odometry::OdometryError& e) {
        failWith(sequence.getFramePaths()[i] + ": " + e.what()
                 + "; use a smaller -voxel");
      }
      const double ms
          = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
      showProgress(
          i + 1, n, ms / static_cast<double>(i + 1), mapper.numAcceptedLoops());
    }
    mapper.optimize();
    const double ms_total
        = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    const pcl_wgicp::PoseVector before = mapper.getOdometryPoses();
    const pcl_wgicp::PoseVector after = mapper.getPoses();

    // ---- report
    const auto& loops = mapper.getLoops();
    std::size_t refused[4] = { 0, 0, 0, 0 };
    for (const auto& l : loops) {
      if (l.accepted)
        continue;
      const std::size_t r = l.reason == "verification did not converge"    ? 0
                            : l.reason == "overlap too small"              ? 1
                            : l.reason == "translation weakly constrained" ? 2
                                                                           : 3;
      ++refused[r];
    }
    std::size_t not_converged = 0;
    for (const auto& r : mapper.getRecords())
      not_converged += r.converged ? 0 : 1;
    report.print("keyframes %zu, loop candidates outside the search radius %zu, "
                 "verified %zu, accepted %zu (refused: %zu not converged, %zu small "
                 "overlap, %zu weakly constrained, %zu correction too large)\n",
                 mapper.numKeyframes(),
                 mapper.numCandidatesOutsideSearchRadius(),
                 loops.size(),
                 mapper.numAcceptedLoops(),
                 refused[0],
                 refused[1],
                 refused[2],
                 refused[3]);
    if (not_converged)
      report.print("odometry: %zu frames did not converge\n", not_converged);
    const auto& times = mapper.getTimes();
    const double k = static_cast<double>(n);
    report.print("time per frame: %.1f ms (%.1f frames/s) = read %.1f + odometry %.1f "
                 "+ descriptor %.2f + loop verification %.1f + pose graph %.1f ms\n",
                 ms_total / k,
                 1000.0 * k / ms_total,
                 ms_load / k,
                 times.odometry / k,
                 times.descriptor / k,
                 times.verification / k,
                 times.optimisation / k);
    const double end_gap
        = (before.back().topRightCorner<3, 1>() - after.back().topRightCorner<3, 1>())
              .norm();
    report.print("loop closure moved the last pose by %.2f m\n", end_gap);
    const auto residuals = mapper.getGraphResiduals();
    report.print(
        "pose graph: median whitened residual %.2f (odometry edges), %.2f (loop "
        "edges)\n",
        residuals.odometry_median,
        residuals.loop_median);
    if (reference) {
      auto drift = [&](const pcl_wgicp::PoseVector& poses) {
        pcl_wgicp::DriftMetrics d = pcl_wgicp::computeKittiDrift(*reference, poses);
        if (d.num_segments == 0)
          d = pcl_wgicp::computeSegmentDrift(
              *reference, poses, pcl_wgicp::shortSegmentLengths());
        return d;
      };
      const auto d0 = drift(before), d1 = drift(after);
      const double ate0 = pcl_wgicp::computeAbsoluteTrajectoryError(*reference, before);
      const double ate1 = pcl_wgicp::computeAbsoluteTrajectoryError(*reference, after);
      const auto rpe0 = pcl_wgicp::summarizeErrors(
          pcl_wgicp::computeRelativePoseErrors(*reference, before).translation_m);
      const auto rpe1 = pcl_wgicp::summarizeErrors(
          pcl_wgicp::computeRelativePoseErrors(*reference, after).translation_m);
      report.print("%-22s %10s %10s %12s %12s\n",
                   "",
                   "ATE (m)",
                   "t_rel (%)",
                   "r_rel (d/100m)",
                   "RPE mean (cm)");
      report.print("%-22s %10.3f %10.3f %12.3f %12.3f\n",
                   "before loop closure",
                   ate0,
                   d0.translation_percent,
                   d0.rotation_deg_per_100m,
                   100.0 * rpe0.mean);
      report.print("%-22s %10.3f %10.3f %12.3f %12.3f\n",
                   "after loop closure",
                   ate1,
                   d1.translation_percent,
                   d1.rotation_deg_per_100m,
                   100.0 * rpe1.mean);
      report.print(
          "ATE after rigid alignment; t_rel / r_rel over %s segments\n",
          d0.num_segments > 0
                  && pcl_wgicp::computeKittiDrift(*reference, before).num_segments > 0
              ? "KITTI 100-800 m"
              : "5-50 m");
    }

    // ---- files
    std::error_code ec;
    fs::create_directories(out, ec);
    if (ec)
      failWith(out + ": cannot create folder (" + ec.message() + ")");
    const fs::path dir(out);
    // Every writer goes through a temporary name (common/atomic_file.h), so a killed
    // program leaves no half-written file.
    pcl_wgicp::saveKittiPoses((dir / "poses.txt").string(), after);
    pcl_wgicp::saveKittiPoses((dir / "odometry_poses.txt").string(), before);
    pcl_wgicp::io::saveTumPoses(
        (dir / "poses.tum").string(),
        after,
        pcl_wgicp::io::sequenceTimestamps(sequence.getFolder(), n));
    pcl_wgicp::common::writeStreamAtomically(
        (dir / "loops.csv").string(), [&](std::ostream& f) {
          f << "query,match,descriptor_distance,yaw_deg,overlap,translation_"
               "information,"
               "correction_m,allowed_correction_m,converged,accepted,reason,"
               "T_match_query (row-major 3x4)\n";
          for (const auto& l : loops) {
            f << l.query << ',' << l.match << ',' << l.descriptor_distance << ','
              << l.yaw_deg << ',' << l.overlap << ',' << l.translation_information
              << ',' << l.correction << ',' << l.allowed_correction << ','
              << l.converged << ',' << l.accepted << ',' << l.reason;
            for (int r = 0; r < 3; ++r)
              for (int c = 0; c < 4; ++c)
                f << (r == 0 && c == 0 ? ",\"" : " ") << l.relative(r, c);
            f << "\"\n";
          }
        });
    const auto map = mapper.buildMap(map_voxel);
    pcl_wgicp::common::writeFileAtomically(
        (dir / "map.pcd").string(), [&](const std::string& p) {
          if (mapper.hasWeights())
            return pcl::io::savePCDFileBinary(p, *map) >= 0;
          pcl::PointCloud<pcl::PointXYZI> plain;
          pcl::copyPointCloud(*map, plain);
          return pcl::io::savePCDFileBinary(p, plain) >= 0;
        });
    drawMap((dir / "map.png").string(), *map, before, after, reference.get(), loops);
    report.print("wrote %s: poses.txt poses.tum odometry_poses.txt loops.csv map.pcd "
                 "(%zu points%s) map.png report.txt\n",
                 out.c_str(),
                 map->size(),
                 mapper.hasWeights() ? ", with weights" : "");
    pcl_wgicp::common::writeStreamAtomically(
        (dir / "report.txt").string(), [&](std::ostream& f) { f << report.text(); });
    return 0;
  } catch (const std::exception& e) {
    failWith(e.what());
  }
}
