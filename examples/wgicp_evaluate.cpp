/*
 * wgicp_evaluate — does the learned weighting earn its keep? (docs/RESULTS.md)
 *
 *   wgicp_evaluate -data ../shared/data -out docs/results
 *
 * On data never used in training — real frames [55, 77) of kitti_raw_0005_even
 * (reference poses) and simulated drives with seeds 301-303 on KITTI trajectories 05,
 * 07, 08 (exact poses) — it runs frame-to-frame odometry (constant-velocity guesses)
 * with our registration plain       no weights (every point 1), k_d = 1 and the
 * evaluation k_d learned     the model's weights (as PointWeightEstimation outputs
 * them), rejection 0-75 % learned_rank  the model's ranking for the rejection, every
 * kept point weighted ~1 random      random rejection at 25/50/75 %, several seeds
 *   planarity   keep the most planar points (the geometric heuristic) at 25/50/75 %
 * and writes per_frame.csv, summary.csv, summary.md (tables and the targets) and
 * error_vs_rejection.svg. Every method sees the same downsampled scans and covariances.
 */
#include "cli_args.h"

#include <pcl_wgicp/common/atomic_file.h>
#include <pcl_wgicp/common/threads.h>
#include <pcl_wgicp/core/cell_neighbourhoods.h>
#include <pcl_wgicp/core/model_io.h>
#include <pcl_wgicp/core/point_features.h>
#include <pcl_wgicp/core/weighted_gicp.h>
#include <pcl_wgicp/eval/odometry_metrics.h>
#include <pcl_wgicp/io/plot_xy.h>
#include <pcl_wgicp/model_path.h>
#include <pcl_wgicp/odometry/odometry.h>
#include <pcl_wgicp/train/dataset.h>
#include <pcl_wgicp/train/trainer.h>

#include <pcl/console/parse.h>
#include <pcl/console/print.h>

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace
{

using Clock = std::chrono::steady_clock;

void
printHelp(const char* program)
{
  std::printf(
      "Usage: %s -out <folder> [options]\n"
      "Compares plain, learned, random and geometric weighting on held-out real and "
      "simulated data.\n"
      "  -out <folder>         results folder (created): per_frame.csv, summary.csv, "
      "summary.md,\n"
      "                        error_vs_rejection.svg\n"
      "  -model <file|name>    weight model (default: the default model)\n"
      "  -data <folder>        data folder (default $PCL_WGICP_DATA_DIR, else "
      "../shared/data);\n"
      "                        without it only the simulated drives (built-in path) "
      "are used\n"
      "  -voxel <m>            voxel size (default 0.5)\n"
      "  -kd <k>               soft correspondences of the compared runs (default 3)\n"
      "  -tau <m>              soft-correspondence scale (default 0.5)\n"
      "  -max_corr <m>         maximum correspondence distance (default 1.5)\n"
      "  -seeds <n>            random-rejection seeds (default 3)\n"
      "  -sim_frames <n>       frames per simulated drive (default 40)\n"
      "  -threads <n>          threads (default: all cores)\n"
      "  -deskew <on|off|own>  deskew the real scans (default on; core/deskew.h, "
      "with plain odometry's\n"
      "                        causal motion estimates; the same scans for every "
      "method); own: with\n"
      "                        each frame's own estimated motion (a second pass)\n"
      "  -split <test|validation>  real frames: the held-out test split [55, 77) "
      "(default) or the\n"
      "                        validation split [44, 55) to select settings on (the "
      "simulated drives\n"
      "                        are then the trainer's validation drives, one in "
      "traffic)\n"
      "  -priors <a,b,..>      motion-prior weights run with plain GICP (default "
      "0.01)\n"
      "  -thresholds <w,..>    adaptive-rejection weight thresholds run with the "
      "model (default 0.5)\n"
      "  -h                    this help\n",
      program);
}

[[noreturn]] void
failWith(const std::string& message)
{
  std::fflush(stdout);
  std::fprintf(stderr, "wgicp_evaluate: %s\n", message.c_str());
  std::exit(1);
}

double
msSince(Clock::time_point t0)
{
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

/** What every method shares for one frame. */
struct Frame {
  pcl_wgicp::train::Cloud::Ptr cloud;
  pcl_wgicp::train::CloudFeatures features;
  std::vector<float> learned;     // deployed weights of the model
  double ms_neighbourhoods = 0.0; // k = 20 covariances of every point
  double ms_first_stage = 0.0;    // a cell model's features (0 for a k-NN model)
  double ms_network = 0.0;
};

struct Method {
  std::string kind; // plain, learned, learned_rank, random, planarity, adaptive, pcl
  double ratio = 0.0;
  int seed = 0;
  int kd = 3;
  double prior = 0.0;     // motion prior weight (plain)
  double threshold = 0.0; // adaptive: drop the points weighted below it
  std::string label() const
  {
    std::ostringstream s;
    if (kind == "pcl")
      return "pcl::GICP";
    s << kind;
    if (kind == "plain")
      s << " (k_d " << kd << ")";
    else if (kind == "adaptive")
      s << " w<" << threshold;
    else
      s << " " << static_cast<int>(std::lround(ratio * 100)) << "%";
    if (kind == "random")
      s << " seed " << seed;
    if (prior > 0.0)
      s << " prior " << prior;
    return s.str();
  }
};

/** The fraction of a frame's points a method drops (the registration's count,
 * core::rejectionCount). */
double
droppedFraction(const Method& m, const std::vector<float>& learned)
{
  if (m.kind == "plain" || m.kind == "pcl")
    return 0.0;
  if (m.kind != "adaptive")
    return m.ratio;
  std::size_t below = 0;
  for (const float w : learned)
    below += w < m.threshold ? 1 : 0;
  const std::size_t n = std::max<std::size_t>(learned.size(), 1);
  return static_cast<double>(pcl_wgicp::core::rejectionCount(
             n, below, 0.0, pcl_wgicp::core::kMaxAdaptiveRejection))
         / static_cast<double>(n);
}

/** Weights of a frame for a method; empty = none (plain). */
std::vector<float>
weightsFor(const Method& m, const Frame& f, std::size_t frame_index)
{
  const std::size_t n = f.cloud->size();
  std::vector<float> w;
  if (m.kind == "learned" || m.kind == "adaptive")
    return f.learned;
  if (m.kind == "learned_rank") {
    w.resize(n);
    for (std::size_t i = 0; i < n; ++i)
      w[i] = 0.99f + 0.01f * f.learned[i];
  } else if (m.kind == "random") {
    std::mt19937 rng(static_cast<std::uint32_t>(1000003u * static_cast<unsigned>(m.seed)
                                                + frame_index));
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    w.resize(n);
    for (auto& x : w)
      x = 0.99f + 0.01f * u(rng);
  } else if (m.kind
             == "planarity") { // of the k = 20 neighbourhood, whatever the model's
    w.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d& l = f.features.eigen[i].eigenvalues; // ascending
      const double planarity = l(2) > 0.0 ? (l(1) - l(0)) / l(2) : 0.0;
      w[i] = 0.99f + 0.01f * static_cast<float>(planarity);
    }
  }
  return w;
}

struct FrameResult {
  double rpe_t = 0.0, rpe_r = 0.0, ms_align = 0.0;
  bool converged = false;
};

struct RunResult {
  std::vector<FrameResult> frames;
  pcl_wgicp::PoseVector estimate;
};

/** The methods that run on the model's weights. */
bool
usesModel(const Method& m)
{
  return m.kind == "learned" || m.kind == "learned_rank" || m.kind == "adaptive";
}

RunResult
runOdometry(const Method& m,
            const std::vector<Frame>& frames,
            const pcl_wgicp::train::Sequence& seq,
            double tau,
            double max_corr,
            int threads,
            bool two_stages)
{
  pcl_wgicp::odometry::OdometryOptions options;
  options.voxel_size = 0.0; // the sequences are downsampled
  options.min_points = 0;
  options.soft_correspondences = m.kd;
  options.soft_scale = tau;
  options.max_correspondence_distance = max_corr;
  options.rejection_ratio = m.kind == "plain" || m.kind == "adaptive" ? 0.0 : m.ratio;
  options.rejection_threshold = m.kind == "adaptive" ? m.threshold : 0.0;
  options.motion_prior = m.prior;
  options.threads = threads;
  const bool pcl_gicp = m.kind == "pcl";
  if (pcl_gicp)
    options.method = pcl_wgicp::odometry::RegistrationMethod::PCL_GICP;
  pcl_wgicp::odometry::Odometry<pcl::PointXYZ, double> odometry(options);
  RunResult out;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    pcl_wgicp::odometry::PreparedFrame<pcl::PointXYZ> frame;
    frame.cloud = frames[i].cloud;
    // pcl::GICP computes its own covariances (timed in its alignment); so does ours
    // for the kept points when a cell model's weights run as deployed (two stages).
    if (!pcl_gicp && !(two_stages && usesModel(m)))
      frame.covariances = frames[i].features.covariances;
    std::vector<float> weights = weightsFor(m, frames[i], i);
    if (!weights.empty())
      frame.weights = std::make_shared<const std::vector<float>>(std::move(weights));
    const pcl_wgicp::odometry::FrameRecord& record = odometry.addPreparedFrame(frame);
    if (i == 0)
      continue;
    FrameResult r;
    r.ms_align = record.ms.registration;
    r.converged = record.converged;
    const pcl_wgicp::PoseError e = pcl_wgicp::computePoseError(
        pcl_wgicp::train::relativePose(seq, i - 1, i), record.relative);
    r.rpe_t = e.translation_m;
    r.rpe_r = e.rotation_deg;
    out.frames.push_back(r);
  }
  out.estimate = odometry.getPoses();
  return out;
}

struct Summary {
  std::vector<double> rpe_t, rpe_r;
  double ms_neighbourhoods = 0.0, ms_network = 0.0, ms_align = 0.0;
  double dropped = 0.0; // sum over frames of the fraction dropped
  int frames = 0, failures = 0;
  std::vector<double> drift; // t_rel per sequence, %
  double meanT() const
  {
    return pcl_wgicp::summarizeErrors(rpe_t).mean;
  }
  double meanR() const
  {
    return pcl_wgicp::summarizeErrors(rpe_r).mean;
  }
  double msTotal() const
  {
    return (ms_neighbourhoods + ms_network + ms_align) / std::max(frames, 1);
  }
};

std::string
fmt(const char* f, double v)
{
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

/** Mean translational RPE (cm) of a kind at a ratio over its seeds: mean, min, max. */
struct Band {
  double mean = NAN, lo = NAN, hi = NAN;
};

/** Error against rejection ratio, one panel per data set: mean (line, dots) and the
 * seeds' range (bars) of each kind, plain GICP dashed; the legend in the first panel.
 * The format follows the extension (.svg, .png, .pdf). */
void
writeSvg(
    const std::string& path,
    const std::vector<std::string>& datasets,
    const std::map<std::string, std::map<std::string, std::map<double, Band>>>& curves,
    const std::map<std::string, double>& plain)
{
  namespace plot = pcl_wgicp::io;
  const std::map<std::string, plot::Colour> colour{
    { "learned", plot::paletteColour(1) },
    { "random", plot::paletteColour(7) },
    { "planarity", plot::paletteColour(0) },
    { "learned_rank", plot::paletteColour(4) }
  };
  std::vector<plot::XyPlot> panels(datasets.size());
  for (std::size_t d = 0; d < datasets.size(); ++d) {
    plot::XyPlot& p = panels[d];
    p.setLabels(datasets[d], "rejected points (%)", "mean translational RPE (cm)");
    p.setIncludeZeroY(true);
    p.setXRange(-3.0, 78.0);
    // The panels share their series and colours: one legend, in the first panel, so no
    // other panel hides a curve under it.
    if (d > 0)
      p.setLegendPlace(plot::LegendPlace::NONE);
    p.addReferenceLine(
        plain.at(datasets[d]), "plain GICP", plot::Colour{ 0.0, 0.0, 0.0 });
    std::size_t k = 0;
    for (const auto& kv : curves.at(datasets[d])) {
      plot::PlotSeries s{ kv.first,
                          {},
                          {},
                          colour.count(kv.first) ? colour.at(kv.first)
                                                 : plot::paletteColour(k),
                          2.0 };
      s.marker_radius = 3.5;
      for (const auto& q : kv.second) {
        s.x.push_back(100.0 * q.first);
        s.y.push_back(q.second.mean);
        s.y_low.push_back(q.second.lo);
        s.y_high.push_back(q.second.hi);
      }
      p.addSeries(s);
      ++k;
    }
  }
  std::vector<const plot::Panel*> pointers;
  for (const plot::XyPlot& p : panels)
    pointers.push_back(&p);
  plot::saveFigure(path, pointers, std::vector<int>(datasets.size(), 520), 400);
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
    std::string out, model_name;
    std::string data = pcl_wgicp::train::defaultDataDirectory();
    double voxel = 0.5, tau = 0.5, max_corr = 1.5;
    int kd = 3, seeds = 3, threads = 0, sim_frames = 40;
    cli::parseArgument(argc, argv, "-out", out);
    cli::parseArgument(argc, argv, "-model", model_name);
    cli::parseArgument(argc, argv, "-data", data);
    cli::parseArgument(argc, argv, "-voxel", voxel);
    cli::parseArgument(argc, argv, "-kd", kd);
    cli::parseArgument(argc, argv, "-tau", tau);
    cli::parseArgument(argc, argv, "-max_corr", max_corr);
    cli::parseArgument(argc, argv, "-seeds", seeds);
    cli::parseArgument(argc, argv, "-sim_frames", sim_frames);
    cli::parseArgument(argc, argv, "-threads", threads);
    std::string deskew_flag = "on", split = "test";
    cli::parseArgument(argc, argv, "-deskew", deskew_flag);
    cli::parseArgument(argc, argv, "-split", split);
    if (deskew_flag != "on" && deskew_flag != "off" && deskew_flag != "own")
      failWith("-deskew must be on, off or own");
    if (split != "test" && split != "validation")
      failWith("-split must be test or validation");
    std::vector<double> priors{ 0.01 }, thresholds{ 0.5 };
    if (pcl::console::find_argument(argc, argv, "-priors") >= 0
        && pcl::console::parse_x_arguments(argc, argv, "-priors", priors) < 0)
      failWith("-priors must be a comma-separated list of numbers");
    if (pcl::console::find_argument(argc, argv, "-thresholds") >= 0
        && pcl::console::parse_x_arguments(argc, argv, "-thresholds", thresholds) < 0)
      failWith("-thresholds must be a comma-separated list of numbers");
    for (const double a : priors)
      if (!(a >= 0.0 && a <= 1e6))
        failWith("-priors must be in [0, 1e6]");
    for (const double t : thresholds)
      if (!(t >= 0.0 && t < 1.0))
        failWith("-thresholds must be in [0, 1)");
    if (out.empty())
      failWith("-out <folder> is required (-h for help)");
    if (!(voxel >= 0.05 && voxel <= 5.0))
      failWith("-voxel must be between 0.05 and 5 m");
    if (kd < 1 || kd > 10 || seeds < 1 || seeds > 20 || sim_frames < 3 || threads < 0)
      failWith("-kd in 1..10, -seeds in 1..20, -sim_frames >= 3 and -threads >= 0 are "
               "required");
    if (!(tau > 0.0 && max_corr > 0.0))
      failWith("-tau and -max_corr must be positive");
    threads = pcl_wgicp::common::resolveThreadCount(threads);
    omp_set_num_threads(threads);
    std::filesystem::create_directories(out);
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);

    const std::string model_path = pcl_wgicp::resolveModelPath(model_name);
    const pcl_wgicp::core::Model model = pcl_wgicp::core::loadModel(model_path);
    bool with_intensity = false;
    pcl_wgicp::core::FeatureNeighbourhood neighbourhood
        = pcl_wgicp::core::FeatureNeighbourhood::nearest;
    if (!pcl_wgicp::core::parseFeatureNames(
            model.feature_names, neighbourhood, with_intensity)
        || with_intensity)
      failWith(model_path
               + ": the model needs features other than the 10 geometric ones");
    const bool two_stages
        = neighbourhood == pcl_wgicp::core::FeatureNeighbourhood::cells;
    pcl_wgicp::core::WeightNetwork<float> network
        = pcl_wgicp::core::makeNetwork<float>(model);
    network.setNumberOfThreads(threads);
    std::printf("model %s\n", model_path.c_str());

    // --- held-out data ---
    const pcl_wgicp::train::DataSplits splits;
    const bool have_data = pcl_wgicp::train::isDataDirectory(data);
    std::vector<std::pair<std::string, std::vector<pcl_wgicp::train::Sequence>>>
        datasets;
    if (have_data) {
      const std::string real = data + "/kitti_raw_0005_even";
      const bool test = split == "test";
      const std::size_t first
          = test ? splits.real_test_first : splits.real_validation_first;
      const std::size_t last
          = test ? splits.real_test_last : splits.real_validation_last;
      const std::string poses = real + "/poses_reference.txt";
      datasets.push_back(
          { test ? "real (held-out frames)" : "real (validation frames)",
            { deskew_flag != "off"
                  ? pcl_wgicp::train::loadRealSequenceDeskewed(real,
                                                               poses,
                                                               first,
                                                               last,
                                                               voxel,
                                                               splits.real_frame_period,
                                                               threads,
                                                               deskew_flag == "own")
                  : pcl_wgicp::train::loadRealSequence(
                      real, poses, first, last, voxel) } });
    } else {
      std::printf("no data folder at %s: simulated drives on the built-in path only\n",
                  data.c_str());
    }
    if (split == "test") {
      std::vector<pcl_wgicp::train::Sequence> sims;
      for (pcl_wgicp::train::SimulatedDrive drive : splits.sim_test) {
        drive.frames = static_cast<std::size_t>(sim_frames);
        sims.push_back(
            pcl_wgicp::train::simulateDrive(drive,
                                            have_data ? data : std::string(),
                                            pcl_wgicp::LidarSimulatorParameters(),
                                            voxel));
      }
      datasets.push_back({ "simulated (unseen seeds)", std::move(sims) });
    } else { // the trainer's simulated validation drives, without and with traffic
      pcl_wgicp::LidarSimulatorParameters traffic;
      traffic.scene.traffic_vehicles = pcl_wgicp::train::DataSplits::kTrafficVehicles;
      for (const bool in_traffic : { false, true }) {
        std::vector<pcl_wgicp::train::Sequence> sims;
        for (pcl_wgicp::train::SimulatedDrive drive :
             in_traffic ? splits.sim_validation_traffic : splits.sim_validation) {
          drive.frames = std::min(drive.frames, static_cast<std::size_t>(sim_frames));
          sims.push_back(pcl_wgicp::train::simulateDrive(
              drive,
              have_data ? data : std::string(),
              in_traffic ? traffic : pcl_wgicp::LidarSimulatorParameters(),
              voxel));
        }
        datasets.push_back(
            { in_traffic ? "simulated validation in traffic" : "simulated validation",
              std::move(sims) });
      }
    }

    std::vector<Method> methods;
    methods.push_back(
        { "plain", 0.0, 0, 1 }); // the registration's default, as pcl::GICP
    if (kd != 1)
      methods.push_back({ "plain", 0.0, 0, kd });
    methods.push_back({ "pcl", 0.0, 0, 1 });
    for (const double a : priors)
      if (a > 0.0)
        methods.push_back({ "plain", 0.0, 0, 1, a });
    for (double r : { 0.0, 0.25, 0.5, 0.75 })
      methods.push_back({ "learned", r, 0, kd });
    for (double r : { 0.25, 0.5, 0.75 })
      methods.push_back({ "learned_rank", r, 0, kd });
    for (double r : { 0.25, 0.5, 0.75 })
      for (int s = 1; s <= seeds; ++s)
        methods.push_back({ "random", r, s, kd });
    for (double r : { 0.25, 0.5, 0.75 })
      methods.push_back({ "planarity", r, 0, kd });
    for (const double t : thresholds)
      methods.push_back({ "adaptive", 0.0, 0, kd, 0.0, t });

    pcl_wgicp::common::AtomicOutputFile per_frame_file(out + "/per_frame.csv");
    std::ostream& per_frame = per_frame_file.stream();
    per_frame << "dataset,sequence,method,kind,ratio,seed,kd,frame,converged,rpe_t_m,"
                 "rpe_r_deg,"
                 "ms_neighbourhoods,ms_network,ms_align,points,dropped\n";
    std::map<std::string, std::map<std::string, Summary>>
        summaries; // dataset -> label -> summary
    for (const auto& dataset : datasets) {
      for (const auto& seq : dataset.second) {
        std::printf("%s: %s, %zu frames, %zu points in the first\n",
                    dataset.first.c_str(),
                    seq.name.c_str(),
                    seq.clouds.size(),
                    seq.clouds[0]->size());
        std::vector<Frame> frames(seq.clouds.size());
        for (std::size_t i = 0; i < frames.size(); ++i) {
          Frame& f = frames[i];
          f.cloud = seq.clouds[i];
          std::string error;
          auto t0 = Clock::now();
          if (!pcl_wgicp::train::computeCloudFeatures(
                  *f.cloud, 20, 1e-3, threads, f.features, error, neighbourhood))
            failWith(seq.name + " frame " + std::to_string(i) + ": " + error);
          f.ms_neighbourhoods = msSince(t0);
          if (two_stages) { // computeCloudFeatures also did this: time it alone
            std::vector<pcl_wgicp::core::NeighbourhoodEigen> eigen;
            t0 = Clock::now();
            pcl_wgicp::core::computeCellNeighbourhoods(
                f.features.points, pcl_wgicp::core::kFeatureCellSize, threads, eigen);
            f.ms_first_stage = msSince(t0);
            f.ms_neighbourhoods = std::max(0.0, f.ms_neighbourhoods - f.ms_first_stage);
          }
          t0 = Clock::now();
          f.learned = pcl_wgicp::train::deployedWeights(network, f.features.features);
          f.ms_network = msSince(t0);
        }
        for (const Method& m : methods) {
          const RunResult run
              = runOdometry(m, frames, seq, tau, max_corr, threads, two_stages);
          Summary& s = summaries[dataset.first][m.label()];
          for (std::size_t i = 1; i < frames.size(); ++i) {
            const FrameResult& r = run.frames[i - 1];
            const bool learned = usesModel(m);
            const double dropped = droppedFraction(m, frames[i].learned);
            // pcl::GICP computes its own neighbourhoods, inside its alignment time;
            // with two stages the model's methods pay the first stage here and the kept
            // points' covariances inside the alignment.
            double ms_neighbourhoods = frames[i].ms_neighbourhoods;
            if (m.kind == "pcl")
              ms_neighbourhoods = 0.0;
            else if (two_stages && learned)
              ms_neighbourhoods = frames[i].ms_first_stage;
            s.dropped += dropped;
            s.rpe_t.push_back(r.rpe_t);
            s.rpe_r.push_back(r.rpe_r);
            s.ms_neighbourhoods += ms_neighbourhoods;
            s.ms_network += learned ? frames[i].ms_network : 0.0;
            s.ms_align += r.ms_align;
            ++s.frames;
            s.failures += r.converged ? 0 : 1;
            per_frame << '"' << dataset.first << "\",\"" << seq.name << "\",\""
                      << m.label() << "\"," << m.kind << ',' << m.ratio << ',' << m.seed
                      << ',' << m.kd << ',' << i << ',' << (r.converged ? 1 : 0) << ','
                      << r.rpe_t << ',' << r.rpe_r << ',' << ms_neighbourhoods << ','
                      << (learned ? frames[i].ms_network : 0.0) << ',' << r.ms_align
                      << ',' << frames[i].cloud->size() << ',' << dropped << '\n';
          }
          const pcl_wgicp::DriftMetrics drift = pcl_wgicp::computeSegmentDrift(
              seq.poses, run.estimate, pcl_wgicp::shortSegmentLengths(), 1);
          if (drift.num_segments > 0)
            s.drift.push_back(drift.translation_percent);
          std::fprintf(stderr,
                       "\r  %-28s mean RPE %.2f cm   ",
                       m.label().c_str(),
                       100.0
                           * pcl_wgicp::summarizeErrors(
                                 std::vector<double>(s.rpe_t.end()
                                                         - static_cast<std::ptrdiff_t>(
                                                             run.frames.size()),
                                                     s.rpe_t.end()))
                                 .mean);
        }
        std::fprintf(stderr, "\n");
      }
    }

    // --- summary ---
    per_frame_file.commit();
    pcl_wgicp::common::AtomicOutputFile csv_file(out + "/summary.csv");
    std::ostream& csv = csv_file.stream();
    csv << "dataset,method,frames,failures,rpe_t_mean_cm,rpe_t_median_cm,rpe_r_mean_"
           "deg,t_rel_short_pct,"
           "ms_neighbourhoods,ms_network,ms_align,ms_total\n";
    std::ostringstream md;
    md << "Model `" << std::filesystem::path(model_path).filename().string()
       << "`, voxel " << voxel << " m, evaluation k_d " << kd << ", tau " << tau
       << " m, max correspondence " << max_corr << " m, " << threads
       << " threads. RPE: frame-to-frame relative pose error; t_rel: KITTI "
       << "drift over 5-50 m segments (mean over sequences); times per frame.\n";
    std::map<std::string, std::map<std::string, std::map<double, Band>>> curves;
    std::map<std::string, double> plain_t;
    std::vector<std::string> names;
    for (const auto& dataset : datasets) {
      const std::string& d = dataset.first;
      names.push_back(d);
      md << "\n### " << d
         << "\n\n| method | frames | not conv. | RPE t mean (cm) | RPE t median (cm) | "
            "RPE r mean (°) | t_rel 5-50 m (%) | dropped (%) | neighbourhoods (ms) | "
            "network (ms) | align (ms) | total (ms) |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
      std::map<std::string, std::map<double, std::vector<double>>> by_kind;
      std::map<std::string, std::map<double, std::vector<double>>> time_by_kind;
      for (const Method& m : methods) {
        const Summary& s = summaries[d][m.label()];
        const pcl_wgicp::ErrorSummary t = pcl_wgicp::summarizeErrors(s.rpe_t);
        double drift = 0.0;
        for (double x : s.drift)
          drift += x / static_cast<double>(s.drift.size());
        const std::string drift_s = s.drift.empty() ? "" : fmt("%.2f", drift);
        csv << '"' << d << "\",\"" << m.label() << "\"," << s.frames << ','
            << s.failures << ',' << 100 * t.mean << ',' << 100 * t.median << ','
            << s.meanR() << ',' << drift_s << ',' << s.ms_neighbourhoods / s.frames
            << ',' << s.ms_network / s.frames << ',' << s.ms_align / s.frames << ','
            << s.msTotal() << '\n';
        md << "| " << m.label() << " | " << s.frames << " | " << s.failures << " | "
           << fmt("%.3f", 100 * t.mean) << " | " << fmt("%.3f", 100 * t.median) << " | "
           << fmt("%.4f", s.meanR()) << " | " << drift_s << " | "
           << fmt("%.0f", 100.0 * s.dropped / std::max(s.frames, 1)) << " | "
           << fmt("%.1f", s.ms_neighbourhoods / s.frames) << " | "
           << fmt("%.1f", s.ms_network / s.frames) << " | "
           << fmt("%.1f", s.ms_align / s.frames) << " | " << fmt("%.1f", s.msTotal())
           << " |\n";
        if (m.kind == "plain" && m.kd == kd && m.prior == 0.0) {
          plain_t[d] = 100 * t.mean;
          by_kind["plain"][0.0].push_back(100 * t.mean);
          time_by_kind["plain"][0.0].push_back(s.msTotal());
        } else if (m.kind != "plain" && m.kind != "pcl" && m.kind != "adaptive") {
          by_kind[m.kind][m.ratio].push_back(100 * t.mean);
          time_by_kind[m.kind][m.ratio].push_back(s.msTotal());
        }
      }
      for (const auto& kind : by_kind)
        if (kind.first != "plain")
          for (const auto& p : kind.second) {
            Band b;
            b.lo = *std::min_element(p.second.begin(), p.second.end());
            b.hi = *std::max_element(p.second.begin(), p.second.end());
            b.mean = 0.0;
            for (double v : p.second)
              b.mean += v / static_cast<double>(p.second.size());
            curves[d][kind.first][p.first] = b;
          }
      // With nothing rejected, random, planarity and learned_rank are plain GICP.
      for (const char* kind : { "random", "planarity", "learned_rank" })
        curves[d][kind][0.0] = Band{ plain_t[d], plain_t[d], plain_t[d] };
      // Targets.
      const double plain = plain_t[d];
      const double plain_ms = time_by_kind["plain"][0.0][0];
      // Paired differences over the frame pairs.
      {
        auto centimetres = [&](const std::string& label) {
          std::vector<double> v = summaries[d][label].rpe_t;
          for (double& x : v)
            x *= 100.0;
          return v;
        };
        auto randomMean = [&](double r) { // per frame, over the seeds
          std::vector<double> mean;
          for (int seed = 1; seed <= seeds; ++seed) {
            const std::vector<double> v
                = centimetres(Method{ "random", r, seed, kd }.label());
            mean.resize(v.size(), 0.0);
            for (std::size_t i = 0; i < v.size(); ++i)
              mean[i] += v[i] / seeds;
          }
          return mean;
        };
        struct Row {
          std::string name;
          std::vector<double> a, b;
        };
        std::vector<Row> rows;
        const std::string plain_label = Method{ "plain", 0.0, 0, kd }.label();
        const std::vector<double> plain_cm = centimetres(plain_label);
        for (const Method& m : methods)
          if (m.label() != plain_label && m.kind != "random")
            rows.push_back(
                { m.label() + " − " + plain_label, centimetres(m.label()), plain_cm });
        for (const double r : { 0.25, 0.5, 0.75 }) {
          const std::string pct = std::to_string(static_cast<int>(r * 100)) + "%";
          rows.push_back({ "random " + pct + " (seed mean) − " + plain_label,
                           randomMean(r),
                           plain_cm });
          const std::vector<double> l
              = centimetres(Method{ "learned", r, 0, kd }.label());
          rows.push_back({ "learned " + pct + " − random " + pct + " (seed mean)",
                           l,
                           randomMean(r) });
          rows.push_back({ "learned " + pct + " − planarity " + pct,
                           l,
                           centimetres(Method{ "planarity", r, 0, kd }.label()) });
        }
        for (const Method& m : methods)
          if (m.kind == "adaptive")
            for (const double r : { 0.25, 0.5 })
              rows.push_back({ m.label() + " − learned "
                                   + std::to_string(static_cast<int>(r * 100)) + "%",
                               centimetres(m.label()),
                               centimetres(Method{ "learned", r, 0, kd }.label()) });
        md << "\nPaired differences of the translational RPE over the frame pairs "
              "(cm; 95 % percentile bootstrap interval of the mean, 10 000 resamples; "
              "a difference is measured only when its interval excludes zero):\n\n"
              "| difference | mean | median | 95 % interval | verdict |\n"
              "|---|---|---|---|---|\n";
        for (const Row& row : rows) {
          const pcl_wgicp::PairedDifference p
              = pcl_wgicp::pairedDifference(row.a, row.b);
          md << "| " << row.name << " | " << fmt("%+.3f", p.mean) << " | "
             << fmt("%+.3f", p.median) << " | [" << fmt("%+.3f", p.low) << ", "
             << fmt("%+.3f", p.high) << "] | "
             << (!p.excludesZero() ? "not distinguishable"
                                   : (p.mean < 0.0 ? "**lower**" : "**higher**"))
             << " |\n";
        }
      }
      md << "\nTargets on " << d << " (mean translational RPE):\n\n";
      for (double r : { 0.25, 0.5, 0.75 }) {
        const double l = curves[d]["learned"][r].mean;
        const double rnd = curves[d]["random"][r].mean;
        const double hr = curves[d]["planarity"][r].mean;
        md << "- " << static_cast<int>(r * 100) << " %: learned " << fmt("%.3f", l)
           << " cm vs random " << fmt("%.3f", rnd) << " (seeds "
           << fmt("%.3f", curves[d]["random"][r].lo) << "–"
           << fmt("%.3f", curves[d]["random"][r].hi) << ") and planarity "
           << fmt("%.3f", hr) << ": "
           << (l < rnd && l < hr ? "**beats both**" : "**does not beat both**") << "\n";
      }
      const double l25 = curves[d]["learned"][0.25].mean,
                   l50 = curves[d]["learned"][0.5].mean;
      const double ms50 = time_by_kind["learned"][0.5][0];
      md << "- 25 %: learned " << fmt("%.3f", l25) << " cm vs plain "
         << fmt("%.3f", plain) << " cm → " << (l25 <= plain ? "**met**" : "**missed**")
         << "\n";
      md << "- 50 %: learned " << fmt("%.3f", l50)
         << " cm = " << fmt("%.2f", l50 / plain)
         << "× plain (≤ 1.10: " << (l50 <= 1.1 * plain ? "**met**" : "**missed**")
         << "); frame time " << fmt("%.1f", ms50) << " vs " << fmt("%.1f", plain_ms)
         << " ms = " << fmt("%.2f", ms50 / plain_ms)
         << "× (≤ 0.70: " << (ms50 <= 0.7 * plain_ms ? "**met**" : "**missed**")
         << ")\n";
    }
    csv_file.commit();
    pcl_wgicp::common::writeStreamAtomically(out + "/summary.md",
                                             [&](std::ostream& f) { f << md.str(); });
    writeSvg(out + "/error_vs_rejection.svg", names, curves, plain_t);
    std::printf("%s", md.str().c_str());
    std::printf(
        "wrote %s/{per_frame.csv,summary.csv,summary.md,error_vs_rejection.svg}\n",
        out.c_str());
    return 0;
  } catch (const std::exception& e) {
    failWith(e.what());
  }
}
