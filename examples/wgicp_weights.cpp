/*
 * wgicp_weights — per-point registration weights of one cloud, as a PCD and a top-view
 * picture.
 *
 *   wgicp_weights cloud.pcd|ply|bin (-model <file> | -geometric) [-voxel 0.2] [-out
 * w.pcd] [-plot w.png]
 *
 * -model    weights from the learned weight network (pcl_wgicp::PointWeightEstimation).
 * -geometric a NON-LEARNED HEURISTIC baseline: weight = planarity (l2 - l1) / l3 of the
 * k-neighbour covariance (eigenvalues l1 <= l2 <= l3), i.e. "keep the most planar
 * points".
 *
 * The PCD holds x, y, z, intensity, weight (pcl_wgicp::PointXYZIW; `pcl_viewer w.pcd`
 * and press the weight field's number key to colour by it). The picture (.png, .svg or
 * .pdf, by extension) is a top view (x to the right, y up, one scale for both axes,
 * axes in metres and a scale bar) with the points coloured by weight on a viridis ramp,
 * drawn in increasing weight so high weights lie on top, and a numbered colour bar.
 * Points whose weight is not finite are left out of the picture.
 */
#include "cli_args.h"

#include <pcl_wgicp/common/atomic_file.h>
#include <pcl_wgicp/common/threads.h>
#include <pcl_wgicp/common/voxel_downsample.h>
#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/io/plot_scatter.h>
#include <pcl_wgicp/io/sequence.h>
#include <pcl_wgicp/point_types.h>
#include <pcl_wgicp/point_weight_estimation.h>

#include <pcl/console/parse.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>

#include <omp.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

using Cloud = pcl::PointCloud<pcl::PointXYZI>;
using WeightCloud = pcl::PointCloud<pcl_wgicp::PointXYZIW>;
using Clock = std::chrono::steady_clock;

namespace
{

[[noreturn]] void
failWith(const std::string& message)
{
  std::fflush(stdout); // the error stays the last line on a shared terminal or pipe
  std::fprintf(stderr, "wgicp_weights: %s\n", message.c_str());
  std::exit(1);
}

void
printHelp(const char* program)
{
  std::printf(
      "Usage: %s <cloud.pcd|ply|bin> (-model <file> | -geometric) [options]\n"
      "Per-point registration weights in [0, 1], written as a PCD with a 'weight' "
      "field and a\n"
      "top-view picture (viridis ramp: dark purple 0, teal 0.5, yellow 1; axes and "
      "scale bar\n"
      "in metres, numbered colour bar).\n"
      "  -model <file|name>  learned weights from this weight-network model\n"
      "  -geometric          NOT LEARNED: heuristic weight = planarity (l2 - l1) / l3 "
      "of the\n"
      "                      k-neighbour covariance eigenvalues (keep-the-most-planar "
      "baseline)\n"
      "  -voxel <m>          voxel size of the downsampling, 0 = none (default 0)\n"
      "  -k <n>              neighbours per covariance, the point included (default "
      "20)\n"
      "  -threads <n>        threads (default: all cores)\n"
      "  -out <file.pcd>     weighted cloud (default weights.pcd; '' to skip)\n"
      "  -plot <file>        top-view picture, .png, .svg or .pdf (default "
      "weights.png;\n"
      "                      '' to skip; -png is the same option)\n"
      "  -h                  this help\n",
      program);
}

Cloud::Ptr
downsample(const Cloud::Ptr& cloud, double voxel)
{
  if (voxel <= 0.0)
    return cloud;
  return pcl_wgicp::common::voxelDownsample<pcl::PointXYZI>(cloud, voxel);
}

/** Heuristic (not learned) weights: planarity (l2 - l1) / l3 of each k-neighbourhood,
 * in [0, 1]. */
WeightCloud
geometricWeights(const Cloud& cloud, int k, int threads)
{
  pcl_wgicp::core::KdTree::Points points(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    points[i] = cloud[i].getVector3fMap();
  pcl_wgicp::core::KdTree tree;
  tree.build(points);
  pcl_wgicp::core::Matrix3dVector covariances;
  std::vector<pcl_wgicp::core::NeighbourhoodEigen> eigen;
  if (!pcl_wgicp::core::computeCovariances(
          tree, points, k, 1e-3, threads, covariances, &eigen))
    throw std::runtime_error("fewer finite points (" + std::to_string(tree.size())
                             + ") than -k " + std::to_string(k));
  WeightCloud out;
  out.resize(cloud.size());
  out.header = cloud.header;
  out.width = cloud.width;
  out.height = cloud.height;
  out.is_dense = cloud.is_dense;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    pcl_wgicp::PointXYZIW& p = out[i];
    p.getVector3fMap() = cloud[i].getVector3fMap();
    p.intensity = cloud[i].intensity;
    if (!points[i].allFinite()) {
      p.weight = std::numeric_limits<float>::quiet_NaN();
      continue;
    }
    const Eigen::Vector3d& l = eigen[i].eigenvalues; // ascending
    const double planarity = l[2] > 0.0 ? (l[1] - l[0]) / l[2] : 0.0;
    p.weight = static_cast<float>(std::clamp(planarity, 0.0, 1.0));
  }
  return out;
}

/** The picture: a top view (metres, one scale for x and y, scale bar) coloured by
 * weight, with a colour bar numbered 0 … 1. The format follows the extension (.png,
 * .svg, .pdf). */
void
drawTopView(const std::string& path, const WeightCloud& cloud, const std::string& title)
{
  std::vector<double> x, y, w;
  x.reserve(cloud.size()), y.reserve(cloud.size()), w.reserve(cloud.size());
  for (const pcl_wgicp::PointXYZIW& p : cloud) {
    x.push_back(p.x);
    y.push_back(p.y);
    w.push_back(p.weight); // non-finite weights and points are skipped by the plot
  }
  pcl_wgicp::io::ScatterPlot plot;
  plot.setLabels(title, "x (m)", "y (m)", "registration weight");
  plot.setPoints(x, y, w);
  plot.setValueRange(0.0, 1.0);
  // 900 wide; as tall as the cloud's footprint needs (one scale for x and y), 400 to
  // 1100.
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (std::isfinite(x[i]) && std::isfinite(y[i]) && std::isfinite(w[i])) {
      x0 = std::min(x0, x[i]), x1 = std::max(x1, x[i]);
      y0 = std::min(y0, y[i]), y1 = std::max(y1, y[i]);
    }
  const double aspect = x1 > x0 && y1 > y0 ? (y1 - y0) / (x1 - x0) : 1.0;
  const int map_width = 900 - 70 - 96; // the axes' left margin and the colour bar
  plot.save(
      path, 900, static_cast<int>(std::clamp(map_width * aspect, 316.0, 1016.0)) + 84);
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
    std::string model, out = "weights.pcd", picture = "weights.png";
    cli::parseArgument(argc, argv, "-plot", picture);
    double voxel = 0.0;
    int k = 20, threads = 0;
    const bool use_model = pcl::console::find_argument(argc, argv, "-model") >= 0;
    const bool geometric = pcl::console::find_switch(argc, argv, "-geometric");
    cli::parseArgument(argc, argv, "-model", model);
    cli::parseArgument(argc, argv, "-voxel", voxel);
    cli::parseArgument(argc, argv, "-k", k);
    cli::parseArgument(argc, argv, "-threads", threads);
    cli::parseArgument(argc, argv, "-out", out);
    cli::parseArgument(argc, argv, "-png", picture);
    if (use_model == geometric)
      failWith("give exactly one of -model <file> and -geometric (see -h)");
    if (use_model && (model.empty() || model[0] == '-'))
      failWith("-model needs a model file or name");
    if (!(voxel >= 0.0 && voxel <= 10.0))
      failWith("-voxel must be in [0, 10] m");
    if (k < 3 || k > 1000 || threads < 0)
      failWith("-k must be in 3..1000, -threads >= 0");
    if (!picture.empty()) { // fail before the work, not after it
      std::string ext = std::filesystem::path(picture).extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) {
        return std::tolower(c);
      });
      if (ext != ".png" && ext != ".svg" && ext != ".pdf")
        failWith(picture + ": unknown picture format '" + ext
                 + "' (use .png, .svg or .pdf)");
    }
    if (argv[1][0] == '-')
      failWith("the first argument must be the input cloud (see -h)");
    if (threads == 0)
      threads = pcl_wgicp::common::resolveThreadCount(0);
    omp_set_num_threads(threads);
    pcl::console::setVerbosityLevel(
        pcl::console::L_ALWAYS); // our errors are one line, PCL's are not

    const Cloud::Ptr full = pcl_wgicp::loadCloud(argv[1]);
    const auto t0 = Clock::now();
    const Cloud::Ptr cloud = downsample(full, voxel);
    std::size_t finite = 0;
    for (const pcl::PointXYZI& p : *cloud)
      finite += p.getVector3fMap().allFinite() ? 1 : 0;
    if (finite < static_cast<std::size_t>(k))
      failWith(std::string(argv[1]) + ": " + std::to_string(finite) + " finite points"
               + (voxel > 0.0 ? " after downsampling" : "") + ", fewer than -k "
               + std::to_string(k));

    WeightCloud weights;
    if (use_model) {
      pcl_wgicp::PointWeightEstimation<pcl::PointXYZI, pcl_wgicp::PointXYZIW> estimator;
      estimator.setModel(
          model); // throws core::ModelError (one line) for a missing or bad model
      estimator.setKSearch(k);
      estimator.setNumberOfThreads(static_cast<unsigned int>(threads));
      estimator.setInputCloud(cloud);
      estimator.compute(weights);
      if (weights.size() != cloud->size())
        failWith(model + ": the weight network produced no weights for this cloud");
    } else
      weights = geometricWeights(*cloud, k, threads);
    const double ms
        = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();

    std::vector<float> w;
    w.reserve(weights.size());
    for (const pcl_wgicp::PointXYZIW& p : weights)
      if (std::isfinite(p.weight))
        w.push_back(p.weight);
    std::sort(w.begin(), w.end());
    const auto median = [&] {
      if (w.empty())
        return std::nan("");
      const std::size_t m = w.size() / 2;
      return w.size() % 2 ? double(w[m]) : 0.5 * (double(w[m - 1]) + double(w[m]));
    };
    std::printf("input %s: %zu points (%zu after voxel %.2f m)\n",
                argv[1],
                full->size(),
                cloud->size(),
                voxel);
    std::printf("weights: %s, k = %d\n",
                use_model ? ("learned, model " + model).c_str()
                          : "GEOMETRIC HEURISTIC (planarity, not learned)",
                k);
    std::printf("weight min %.4f, median %.4f, max %.4f over %zu points\n",
                w.empty() ? std::nan("") : w.front(),
                median(),
                w.empty() ? std::nan("") : w.back(),
                w.size());
    std::printf("time: %.1f ms (downsampling + weights)\n", ms);
    if (!out.empty()) {
      pcl_wgicp::common::writeFileAtomically(out, [&](const std::string& tmp) {
        return pcl::io::savePCDFileBinary(tmp, weights) >= 0;
      });
      std::printf("wrote %s (x y z intensity weight)\n", out.c_str());
    }
    if (!picture.empty()) {
      const std::string name = std::filesystem::path(argv[1]).filename().string();
      drawTopView(
          picture,
          weights,
          (use_model ? "Learned weights, " : "Planarity heuristic (not learned), ")
              + name);
      std::printf("wrote %s (top view, colour = weight, colour bar 0 to 1)\n",
                  picture.c_str());
    }
    return 0;
  } catch (const std::exception& e) {
    failWith(e.what());
  }
}
