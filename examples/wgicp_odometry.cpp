/*
 * wgicp_odometry — frame-to-frame lidar odometry over a sequence with the weighted
 * GICP.
 *
 *   wgicp_odometry <sequence folder> [-voxel 0.25] [-model <file>] [-rejection 0.2]
 * [-compare] -out run
 *
 * The sequence is a folder of PCD files (sorted by name) or a KITTI velodyne/ folder.
 * Each frame is voxel-downsampled and registered to the previous one, starting from a
 * constant-velocity guess. The covariances computed for a frame as source are handed to
 * the next alignment as target covariances, so every cloud's neighbourhoods are
 * computed once. With -model, per-point weights come from
 * pcl_wgicp::PointWeightEstimation (which also provides the covariances).
 *
 * With reference poses (-poses, or poses.txt / poses_reference.txt next to the frames)
 * it reports per-frame relative pose errors, KITTI t_rel / r_rel (or, for sequences
 * shorter than 100 m, the same definition over 5…50 m segments) and the ATE. -out
 * writes, per method, KITTI and TUM poses and a per-frame CSV, and one picture
 * (trajectory.png): the trajectories from above and, with reference poses, the
 * translational error of every frame against the distance travelled.
 */
#include "cli_args.h"
#include "deskew_option.h"
#include "reference_poses.h"

#include <pcl_wgicp/common/stopwatch.h>
#include <pcl_wgicp/common/threads.h>
#include <pcl_wgicp/eval/odometry_metrics.h>
#include <pcl_wgicp/io/odometry_csv.h>
#include <pcl_wgicp/io/plot_xy.h>
#include <pcl_wgicp/io/pose_formats.h>
#include <pcl_wgicp/io/sequence.h>
#include <pcl_wgicp/odometry/odometry.h>

#include <pcl/console/parse.h>

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using Cloud = pcl::PointCloud<pcl::PointXYZI>;
using pcl_wgicp::common::Clock;
using pcl_wgicp::common::msSince;

namespace
{

[[noreturn]] void
failWith(const std::string& message)
{
  std::fflush(stdout); // the error stays the last line on a shared terminal or pipe
  std::fprintf(stderr, "wgicp_odometry: %s\n", message.c_str());
  std::exit(1);
}

void
printHelp(const char* program)
{
  std::printf(
      "Usage: %s <sequence folder> [options]\n"
      "Frame-to-frame odometry with "
      "pcl_wgicp::WeightedGeneralizedIterativeClosestPoint.\n"
      "  <sequence folder>     PCD files (sorted by name) or a KITTI velodyne/ folder "
      "of .bin scans\n"
      "  -voxel <m>            voxel size of the downsampling (default 0.25: the knee "
      "of the error-per-time\n"
      "                        curve in docs/RESULTS.md; 0.5 is about twice as fast "
      "and half as accurate)\n"
      "  -model <file|name>    weight the points with this weight-network model\n"
      "  -rejection <r>        drop the fraction r of lowest-weighted points (needs "
      "-model; default 0)\n"
      "  -kd <k>               target neighbours per point: 1 = hard GICP (default), "
      ">= 2 soft\n"
      "  -max_corr <m>         maximum correspondence distance (default 1.5)\n"
      "  -threads <n>          threads (default: all cores)\n"
      "  -poses <file>         reference poses, KITTI format in frame 0's lidar "
      "coordinates\n"
      "                        (default: poses.txt or poses_reference.txt beside the "
      "frames)\n"
      "  -first <i>            start at frame i (default 0)\n"
      "  -max_frames <n>       use only n frames\n"
      "  -deskew <auto|on|off> motion-compensate raw spinning-lidar scans (by a PCD "
      "time field t/time/\n"
      "                        timestamp, else KITTI HDL-64E timing from the "
      "azimuth); auto (default):\n"
      "                        when the first frame has a time field or is a full "
      "raw sweep; -no_deskew = off\n"
      "  -frame_period <s>     seconds between frames, for deskewing (default: from "
      "times.txt, else 0.1)\n"
      "  -deskew_passes <n>    1, or 2: deskew again with each frame's own registered "
      "motion and register\n"
      "                        once more (about twice the registration time; default "
      "1)\n"
      "  -motion_prior <a>     keep weakly constrained directions near the "
      "constant-velocity guess\n"
      "                        (weight a x the data's mean information; default 0 = "
      "off)\n"
      "  -rejection_threshold <w>  also drop the points weighted below w (adaptive "
      "rejection, needs -model)\n"
      "  -compare              also run pcl::GeneralizedIterativeClosestPoint (and, "
      "with -model,\n"
      "                        our registration without weights) on the same frames\n"
      "  -out <folder>         write <method>_poses.txt (KITTI), <method>_poses.tum "
      "(TUM, for evo),\n"
      "                        <method>_frames.csv and trajectory.png\n"
      "  -h                    this help\n",
      program);
}

// ---- odometry
// ----------------------------------------------------------------------------------

using Odometry = pcl_wgicp::odometry::Odometry<pcl::PointXYZI>;

/** One registration method running its own odometry over the frames. */
struct Method {
  std::string name;
  std::array<std::uint8_t, 3> colour;
  std::shared_ptr<Odometry> odometry;
  pcl_wgicp::PoseVector poses;
};

/** An odometry with the common options, for one method (model and rejection apply
 * to the weighted one only). */
std::shared_ptr<Odometry>
makeOdometry(pcl_wgicp::odometry::OdometryOptions o,
             pcl_wgicp::odometry::RegistrationMethod method,
             bool weighted)
{
  o.method = method;
  if (!weighted) {
    o.model.clear();
    o.rejection_ratio = 0.0;
    o.rejection_threshold = 0.0;
  }
  if (method == pcl_wgicp::odometry::RegistrationMethod::PCL_GICP)
    o.motion_prior = 0.0;
  return std::make_shared<Odometry>(o);
}

void
showProgress(std::size_t done, std::size_t total, double ms_per_frame)
{
  const int width = 40;
  const int filled = static_cast<int>(width * done / std::max<std::size_t>(total, 1));
  std::fprintf(stderr,
               "\r[%s%s] %zu/%zu frames, %.0f ms/frame ",
               std::string(filled, '#').c_str(),
               std::string(width - filled, ' ').c_str(),
               done,
               total,
               ms_per_frame);
  if (done == total)
    std::fprintf(stderr, "\n");
  std::fflush(stderr);
}

/** trajectory.png: the top view (metres, legend, start, scale bar) and, with reference
 * poses, the translational error of every frame against the distance travelled, side by
 * side. */
void
drawTrajectories(const std::string& path,
                 const std::vector<Method>& methods,
                 const pcl_wgicp::PoseVector* reference)
{
  namespace plot = pcl_wgicp::io;
  plot::XyPlot top;
  top.setLabels("Trajectories, top view", "x (m)", "y (m)");
  top.setEqualAspect(true, "m");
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
  for (std::size_t k = 0; k < methods.size(); ++k) {
    top.addSeries(
        series(methods[k].name, methods[k].poses, plot::paletteColour(k), 2.0));
    plot::PlotSeries end
        = series("", { methods[k].poses.back() }, plot::paletteColour(k), 0.0);
    end.marker_radius
        = 4.5; // where each method ends: drift shows as a gap between the dots
    top.addSeries(end);
  }
  top.addMarker(0.0, 0.0, "start");
  if (!reference) {
    top.save(path, 760, 680);
    return;
  }
  plot::XyPlot error;
  error.setLabels("Translational error per frame",
                  "distance travelled (m)",
                  "relative pose error (cm)");
  error.setIncludeZeroY(true);
  const std::vector<float> travelled = pcl_wgicp::trajectoryDistances(*reference);
  const std::vector<double> distance(travelled.begin(), travelled.end());
  for (std::size_t k = 0; k < methods.size(); ++k) {
    const auto rpe = pcl_wgicp::computeRelativePoseErrors(*reference, methods[k].poses);
    plot::PlotSeries s{ "", {}, {}, plot::paletteColour(k), 1.6 };
    s.marker_radius = 2.5;
    double sum = 0.0;
    std::size_t finite = 0;
    for (std::size_t i = 0; i < rpe.translation_m.size() && i + 1 < distance.size();
         ++i) {
      s.x.push_back(distance[i + 1]);
      s.y.push_back(100.0 * rpe.translation_m[i]);
      if (std::isfinite(s.y.back()))
        sum += s.y.back(), ++finite;
    }
    char name[160];
    std::snprintf(name,
                  sizeof(name),
                  "%s (mean %.2f cm)",
                  methods[k].name.c_str(),
                  sum / std::max<std::size_t>(1, finite));
    s.name = name;
    error.addSeries(s);
  }
  plot::saveFigure(path, { &top, &error }, { 700, 760 }, 680);
}

std::string
formatValue(double v, const char* format)
{
  if (!std::isfinite(v))
    return "n/a";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, v);
  return buffer;
}

} // namespace

int
main(int argc, char** argv)
{
  if (argc < 2 || pcl::console::find_switch(argc, argv, "-h")
      || pcl::console::find_switch(argc, argv, "--help")) {
    printHelp(argv[0]);
    return argc < 2 ? 1 : 0;
  }
  try {
    const std::string folder = argv[1];
    if (!folder.empty() && folder[0] == '-')
      failWith("the first argument must be the sequence folder (see -h)");
    double voxel = 0.25, rejection = 0.0, max_corr = 1.5;
    int kd = 1, threads = 0, max_frames = 0;
    std::string model, poses_path, out;
    cli::parseArgument(argc, argv, "-voxel", voxel);
    cli::parseArgument(argc, argv, "-rejection", rejection);
    cli::parseArgument(argc, argv, "-max_corr", max_corr);
    cli::parseArgument(argc, argv, "-kd", kd);
    cli::parseArgument(argc, argv, "-threads", threads);
    cli::parseArgument(argc, argv, "-max_frames", max_frames);
    int first = 0;
    cli::parseArgument(argc, argv, "-first", first);
    if (first < 0)
      failWith("-first must not be negative");
    cli::parseArgument(argc, argv, "-model", model);
    cli::parseArgument(argc, argv, "-poses", poses_path);
    cli::parseArgument(argc, argv, "-out", out);
    double frame_period = 0.0;
    cli::parseArgument(argc, argv, "-frame_period", frame_period);
    if (!(frame_period >= 0.0 && frame_period < 10.0))
      failWith("-frame_period must be in (0, 10) s");
    const cli::DeskewMode deskew_mode = cli::parseDeskew(argc, argv);
    double motion_prior = 0.0, rejection_threshold = 0.0;
    int deskew_passes = 1;
    cli::parseArgument(argc, argv, "-deskew_passes", deskew_passes);
    if (deskew_passes < 1 || deskew_passes > 2)
      failWith("-deskew_passes must be 1 or 2");
    cli::parseArgument(argc, argv, "-motion_prior", motion_prior);
    cli::parseArgument(argc, argv, "-rejection_threshold", rejection_threshold);
    if (!(motion_prior >= 0.0 && motion_prior <= 1e6))
      failWith("-motion_prior must be in [0, 1e6]");
    if (!(rejection_threshold >= 0.0 && rejection_threshold < 1.0))
      failWith("-rejection_threshold must be in [0, 1)");
    if (rejection_threshold > 0.0 && model.empty())
      failWith("-rejection_threshold needs -model (weights to reject by)");
    const bool compare = pcl::console::find_switch(argc, argv, "-compare");
    if (!(voxel > 0.0 && voxel <= 10.0))
      failWith("-voxel must be in (0, 10] m");
    if (!(rejection >= 0.0 && rejection < 1.0))
      failWith("-rejection must be in [0, 1)");
    if (rejection > 0.0 && model.empty())
      failWith("-rejection needs -model (without weights every point weighs 1)");
    if (kd < 1 || kd > 32)
      failWith("-kd must be between 1 and 32");
    if (!(max_corr > 0.0))
      failWith("-max_corr must be positive");
    if (threads < 0 || max_frames < 0)
      failWith("-threads and -max_frames must not be negative");
    if (threads == 0)
      threads = pcl_wgicp::common::resolveThreadCount(0);
    omp_set_num_threads(threads);

    const pcl_wgicp::LidarSequence sequence(folder);
    const std::size_t offset = static_cast<std::size_t>(first);
    std::size_t n = sequence.size() > offset ? sequence.size() - offset : 0;
    if (max_frames > 0)
      n = std::min<std::size_t>(n, static_cast<std::size_t>(max_frames));
    if (n < 2)
      failWith(sequence.getFolder() + " has fewer than 2 frames to register"
               + (offset > 0 ? " from -first " + std::to_string(offset) : ""));
    const cli::TimedFrame first_frame = cli::loadTimedFrame(sequence, offset);
    const bool deskew = cli::resolveDeskew(deskew_mode, first_frame);
    frame_period = cli::resolveFramePeriod(frame_period, sequence.getFolder(), n);

    poses_path = cli::findReferencePoses(poses_path, folder, sequence.getFolder());
    std::unique_ptr<pcl_wgicp::PoseVector> reference;
    if (!poses_path.empty())
      reference.reset(
          new pcl_wgicp::PoseVector(cli::loadReferencePoses(poses_path, n, offset)));

    using pcl_wgicp::odometry::RegistrationMethod;
    pcl_wgicp::odometry::OdometryOptions options;
    options.deskew = deskew;
    options.deskew_passes = deskew_passes;
    options.frame_period = frame_period;
    options.voxel_size = voxel;
    options.model = model;
    options.rejection_ratio = rejection;
    options.rejection_threshold = rejection_threshold;
    options.motion_prior = motion_prior;
    options.soft_correspondences = kd;
    options.max_correspondence_distance = max_corr;
    options.threads = threads;
    std::vector<Method> methods;
    methods.push_back({ model.empty() ? "wgicp" : "wgicp_weighted",
                        { 30, 90, 220 },
                        makeOdometry(options, RegistrationMethod::WGICP, true),
                        {} });
    if (compare) {
      methods.push_back({ "pcl_gicp",
                          { 220, 40, 40 },
                          makeOdometry(options, RegistrationMethod::PCL_GICP, false),
                          {} });
      if (!model.empty())
        methods.push_back({ "wgicp_unweighted",
                            { 20, 170, 60 },
                            makeOdometry(options, RegistrationMethod::WGICP, false),
                            {} });
    }
    std::printf("sequence: %s (%zu of %zu frames, %s)\n",
                sequence.getFolder().c_str(),
                n,
                sequence.size(),
                sequence.getFormat() == pcl_wgicp::LidarSequence::Format::PCD
                    ? "PCD"
                    : "KITTI .bin");
    std::printf("reference poses: %s\n",
                poses_path.empty() ? "none" : poses_path.c_str());
    std::printf(
        "voxel %.2f m, max correspondence %.2f m, k_d %d, %s, threads %d\n",
        voxel,
        max_corr,
        kd,
        model.empty()
            ? "no weights"
            : ("model " + model + ", rejection " + std::to_string(rejection)).c_str(),
        threads);
    std::printf(
        "scans: %s%s%s\n",
        (cli::describeDeskew(deskew_mode, deskew, first_frame)
         + (deskew ? ", frames " + formatValue(frame_period, "%.3g") + " s apart" : ""))
            .c_str(),
        motion_prior > 0.0 ? (", motion prior " + std::to_string(motion_prior)).c_str()
                           : "",
        rejection_threshold > 0.0
            ? (", rejection threshold " + std::to_string(rejection_threshold)).c_str()
            : "");

    std::vector<double> ms_load(n);
    std::vector<std::string> file_names(n);
    double ms_total = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const auto frame_start = Clock::now();
      const auto t = Clock::now();
      const cli::TimedFrame frame
          = i == 0 ? first_frame : cli::loadTimedFrame(sequence, offset + i);
      const Cloud::Ptr& cloud = frame.cloud;
      ms_load[i] = msSince(t);
      file_names[i]
          = fs::path(sequence.getFramePaths()[offset + i]).filename().string();
      for (Method& m : methods) {
        try {
          m.poses.push_back(m.odometry->addFrame(cloud, frame.times).pose);
        } catch (const pcl_wgicp::odometry::OdometryError& e) {
          failWith(sequence.getFramePaths()[offset + i] + ": " + e.what()
                   + "; use a smaller -voxel");
        }
      }
      ms_total += msSince(frame_start);
      showProgress(i + 1, n, ms_total / static_cast<double>(i + 1));
    }

    // ---- report ----
    std::printf("\n%-18s %6s %9s %9s %9s %9s %10s %10s %8s %7s %7s %7s %7s\n",
                "method",
                "frames",
                "rpe_t_cm",
                "rpe_t_med",
                "rpe_r_deg",
                "rpe_r_med",
                "t_rel_%",
                "r_rel_d100",
                "ate_m",
                "ms_pre",
                "ms_inf",
                "ms_aln",
                "ms_tot");
    std::string drift_label = "KITTI 100-800 m";
    for (const Method& m : methods) {
      pcl_wgicp::ErrorSummary st, sr;
      pcl_wgicp::DriftMetrics drift;
      double ate = std::nan("");
      st.mean = st.median = sr.mean = sr.median = std::nan("");
      drift.translation_percent = drift.rotation_deg_per_100m = std::nan("");
      if (reference) {
        const auto rpe = pcl_wgicp::computeRelativePoseErrors(*reference, m.poses);
        st = pcl_wgicp::summarizeErrors(rpe.translation_m);
        sr = pcl_wgicp::summarizeErrors(rpe.rotation_deg);
        drift = pcl_wgicp::computeKittiDrift(*reference, m.poses);
        if (drift.num_segments == 0) {
          drift = pcl_wgicp::computeSegmentDrift(
              *reference, m.poses, pcl_wgicp::shortSegmentLengths());
          drift_label = "short segments 5-50 m";
        }
        ate = pcl_wgicp::computeAbsoluteTrajectoryError(
            *reference, m.poses, pcl_wgicp::AteAlignment::RIGID);
      }
      double pre = 0, inf = 0, aln = 0;
      std::size_t failed = 0;
      for (const pcl_wgicp::odometry::FrameRecord& r : m.odometry->getRecords()) {
        pre += r.ms.deskew + r.ms.downsample;
        inf += r.ms.neighbourhoods + r.ms.network;
        aln += r.ms.registration;
        failed += r.converged ? 0 : 1;
      }
      const double k = static_cast<double>(m.odometry->getRecords().size());
      std::printf(
          "%-18s %6zu %9s %9s %9s %9s %10s %10s %8s %7.1f %7.1f %7.1f %7.1f%s\n",
          m.name.c_str(),
          m.poses.size(),
          formatValue(100.0 * st.mean, "%.2f").c_str(),
          formatValue(100.0 * st.median, "%.2f").c_str(),
          formatValue(sr.mean, "%.3f").c_str(),
          formatValue(sr.median, "%.3f").c_str(),
          formatValue(drift.translation_percent, "%.2f").c_str(),
          formatValue(drift.rotation_deg_per_100m, "%.2f").c_str(),
          formatValue(ate, "%.3f").c_str(),
          pre / k,
          inf / k,
          aln / k,
          (pre + inf + aln) / k,
          failed ? ("  (" + std::to_string(failed) + " not converged)").c_str() : "");
    }
    if (reference)
      std::printf("t_rel / r_rel: %s; RPE over consecutive frames; ATE after rigid "
                  "alignment.\n",
                  drift_label.c_str());
    else
      std::printf("no reference poses: errors n/a (give -poses).\n");

    if (!out.empty()) {
      std::error_code ec;
      fs::create_directories(out, ec);
      if (ec)
        failWith(out + ": cannot create folder (" + ec.message() + ")");
      for (const Method& m : methods) {
        pcl_wgicp::io::saveOdometryPoses(
            (fs::path(out) / (m.name + "_poses.txt")).string(),
            m.odometry->getRecords());
        // The same poses for evo & co.: TUM format, times from times.txt (else i * 0.1
        // s).
        pcl_wgicp::io::saveTumPoses(
            (fs::path(out) / (m.name + "_poses.tum")).string(),
            m.poses,
            pcl_wgicp::io::sequenceTimestamps(sequence.getFolder(), m.poses.size()));
        pcl_wgicp::RelativePoseErrors rpe;
        if (reference)
          rpe = pcl_wgicp::computeRelativePoseErrors(*reference, m.poses);
        pcl_wgicp::io::saveOdometryFramesCsv(
            (fs::path(out) / (m.name + "_frames.csv")).string(),
            m.odometry->getRecords(),
            file_names,
            ms_load,
            reference ? &rpe : nullptr);
      }
      drawTrajectories(
          (fs::path(out) / "trajectory.png").string(), methods, reference.get());
      std::printf("wrote %s: ", out.c_str());
      for (const Method& m : methods)
        std::printf("%s_poses.txt %s_poses.tum %s_frames.csv ",
                    m.name.c_str(),
                    m.name.c_str(),
                    m.name.c_str());
      std::printf("trajectory.png (top view%s)\n",
                  reference ? " and error per frame" : "");
    }
    return 0;
  } catch (const std::exception& e) {
    failWith(e.what());
  }
}
