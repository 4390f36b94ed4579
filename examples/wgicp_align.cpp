/*
 * wgicp_align — register two point clouds (PCD or PLY) with the weighted GICP.
 *
 *   wgicp_align source.pcd target.pcd [-voxel 0.1] [-out aligned.pcd] [-reference
 * T.txt]
 *
 * Prints the 4×4 transform T_target_source (p_target = T · p_source), the fitness score
 * (mean squared distance of corresponding points, m²), convergence and the time, and
 * writes the full-resolution source cloud moved into the target frame.
 */
#include "cli_args.h"

#include <pcl_wgicp/common/atomic_file.h>
#include <pcl_wgicp/common/threads.h>
#include <pcl_wgicp/common/voxel_downsample.h>
#include <pcl_wgicp/io/sequence.h>
#include <pcl_wgicp/point_weight_estimation.h>
#include <pcl_wgicp/wgicp.h>

#include <pcl/common/transforms.h>
#include <pcl/console/parse.h>
#include <pcl/io/pcd_io.h>

#include <omp.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

using Cloud = pcl::PointCloud<pcl::PointXYZI>;
using Clock = std::chrono::steady_clock;

namespace
{

[[noreturn]] void
failWith(const std::string& message)
{
  std::fflush(stdout); // the error stays the last line on a shared terminal or pipe
  std::fprintf(stderr, "wgicp_align: %s\n", message.c_str());
  std::exit(1);
}

void
printHelp(const char* program)
{
  std::printf(
      "Usage: %s <source.pcd|ply> <target.pcd|ply> [options]\n"
      "Aligns source to target with "
      "pcl_wgicp::WeightedGeneralizedIterativeClosestPoint.\n"
      "  -voxel <m>          voxel size of the downsampling, 0 = none (default 0.1)\n"
      "  -max_corr <m>       maximum correspondence distance (default 5, as "
      "pcl::GICP)\n"
      "  -max_iterations <n> outer iterations (default 200)\n"
      "  -guess <file>       initial T_target_source: 12 or 16 numbers (default "
      "identity)\n"
      "  -reference <file>   known T_target_source (12 or 16 numbers) to report the "
      "error against\n"
      "  -model <file|name>  weight the points with this weight-network model\n"
      "  -rejection <r>      drop the fraction r of lowest-weighted points (needs "
      "-model)\n"
      "  -kd <k>             target neighbours per point (1 = hard GICP, default)\n"
      "  -threads <n>        threads (default: all cores)\n"
      "  -out <file.pcd>     aligned source cloud (default aligned.pcd; '' to skip)\n"
      "  -h                  this help\n",
      program);
}

Eigen::Matrix4d
loadMatrix(const std::string& path)
{
  std::ifstream in(path);
  if (!in)
    throw pcl_wgicp::SequenceError(path + ": cannot open for reading");
  std::vector<double> v;
  std::string word;
  while (in >> word) {
    char* end = nullptr;
    const double x = std::strtod(word.c_str(), &end);
    if (end == word.c_str() || *end != '\0' || !std::isfinite(x))
      throw pcl_wgicp::SequenceError(path + ": '" + word + "' (value "
                                     + std::to_string(v.size() + 1)
                                     + ") is not a finite number");
    v.push_back(x);
  }
  if (v.size() != 12 && v.size() != 16)
    throw pcl_wgicp::SequenceError(
        path + ": expected 12 or 16 numbers (a 3x4 or 4x4 matrix), found "
        + std::to_string(v.size()));
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  for (int r = 0; r < (v.size() == 16 ? 4 : 3); ++r)
    for (int c = 0; c < 4; ++c)
      T(r, c) = v[4 * r + c];
  return T;
}

Cloud::Ptr
downsample(const Cloud::Ptr& cloud, double voxel)
{
  if (voxel <= 0.0)
    return cloud;
  return pcl_wgicp::common::voxelDownsample<pcl::PointXYZI>(cloud, voxel);
}

} // namespace

int
main(int argc, char** argv)
{
  if (argc < 3 || pcl::console::find_switch(argc, argv, "-h")
      || pcl::console::find_switch(argc, argv, "--help")) {
    printHelp(argv[0]);
    return argc < 3 && !pcl::console::find_switch(argc, argv, "-h") ? 1 : 0;
  }
  try {
    double voxel = 0.1, max_corr = 5.0, rejection = 0.0;
    int max_iterations = 200, kd = 1, threads = 0;
    std::string guess_path, reference_path, model, out = "aligned.pcd";
    cli::parseArgument(argc, argv, "-voxel", voxel);
    cli::parseArgument(argc, argv, "-max_corr", max_corr);
    cli::parseArgument(argc, argv, "-max_iterations", max_iterations);
    cli::parseArgument(argc, argv, "-guess", guess_path);
    cli::parseArgument(argc, argv, "-reference", reference_path);
    cli::parseArgument(argc, argv, "-model", model);
    cli::parseArgument(argc, argv, "-rejection", rejection);
    cli::parseArgument(argc, argv, "-kd", kd);
    cli::parseArgument(argc, argv, "-threads", threads);
    cli::parseArgument(argc, argv, "-out", out);
    if (!(voxel >= 0.0 && voxel <= 10.0))
      failWith("-voxel must be in [0, 10] m");
    if (!(max_corr > 0.0) || max_iterations < 1 || kd < 1 || kd > 32 || threads < 0)
      failWith("-max_corr must be positive, -max_iterations >= 1, -kd in 1..32, "
               "-threads >= 0");
    if (!(rejection >= 0.0 && rejection < 1.0))
      failWith("-rejection must be in [0, 1)");
    if (rejection > 0.0 && model.empty())
      failWith("-rejection needs -model (without weights every point weighs 1)");
    if (threads == 0)
      threads = pcl_wgicp::common::resolveThreadCount(0);
    omp_set_num_threads(threads);

    const Cloud::Ptr source_full = pcl_wgicp::loadCloud(argv[1]);
    const Cloud::Ptr target_full = pcl_wgicp::loadCloud(argv[2]);
    const Eigen::Matrix4d guess
        = guess_path.empty() ? Eigen::Matrix4d::Identity() : loadMatrix(guess_path);

    const auto t0 = Clock::now();
    const Cloud::Ptr source = downsample(source_full, voxel);
    const Cloud::Ptr target = downsample(target_full, voxel);
    if (source->size() < 30 || target->size() < 30)
      failWith("fewer than 30 points after downsampling (source "
               + std::to_string(source->size()) + ", target "
               + std::to_string(target->size()) + "); use a smaller -voxel");
    const auto t1 = Clock::now();

    using Reg = pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZI,
                                                                    pcl::PointXYZI>;
    Reg reg;
    reg.setNumberOfThreads(static_cast<unsigned int>(threads));
    reg.setMaxCorrespondenceDistance(max_corr);
    reg.setMaximumIterations(max_iterations);
    reg.setSoftCorrespondences(kd);
    reg.setRejectionRatio(rejection);
    reg.setInputSource(source);
    reg.setInputTarget(target);
    if (!model.empty()) {
      pcl_wgicp::PointWeightEstimation<pcl::PointXYZI> estimator;
      estimator.setModel(model);
      estimator.setNumberOfThreads(static_cast<unsigned int>(threads));
      for (const bool is_source : { true, false }) {
        pcl::PointCloud<pcl_wgicp::PointWeight>::Ptr weights(
            new pcl::PointCloud<pcl_wgicp::PointWeight>);
        estimator.setInputCloud(is_source ? source : target);
        estimator.compute(*weights);
        if (is_source) {
          reg.setSourceCovariances(estimator.getCovariances());
          reg.setSourceWeights(weights);
        } else {
          reg.setTargetCovariances(estimator.getCovariances());
          reg.setTargetWeights(weights);
        }
      }
    }
    const auto t2 = Clock::now();
    Cloud aligned;
    reg.align(aligned, guess.cast<float>());
    const auto t3 = Clock::now();
    const Eigen::Matrix4d T = reg.getFinalTransformation().cast<double>();
    auto ms = [](Clock::time_point a, Clock::time_point b) {
      return std::chrono::duration<double, std::milli>(b - a).count();
    };

    std::printf("source %s: %zu points (%zu after voxel %.2f m)\n",
                argv[1],
                source_full->size(),
                source->size(),
                voxel);
    std::printf("target %s: %zu points (%zu after voxel %.2f m)\n",
                argv[2],
                target_full->size(),
                target->size(),
                voxel);
    std::printf("converged: %s\n", reg.hasConverged() ? "yes" : "no");
    std::printf("T_target_source:\n");
    for (int r = 0; r < 4; ++r)
      std::printf("  % .7f % .7f % .7f % .7f\n", T(r, 0), T(r, 1), T(r, 2), T(r, 3));
    std::printf("fitness score: %.6f m^2 (mean squared correspondence distance)\n",
                reg.getFitnessScore(max_corr));
    std::printf("time: %.1f ms downsampling, %.1f ms weights, %.1f ms alignment\n",
                ms(t0, t1),
                ms(t1, t2),
                ms(t2, t3));
    if (!reference_path.empty()) {
      const Eigen::Matrix4d E = loadMatrix(reference_path).inverse() * T;
      const double angle
          = Eigen::AngleAxisd(Eigen::Matrix3d(E.topLeftCorner<3, 3>())).angle() * 180.0
            / M_PI;
      std::printf("error vs %s: %.4f m, %.4f deg\n",
                  reference_path.c_str(),
                  E.topRightCorner<3, 1>().norm(),
                  angle);
    }
    if (!out.empty()) {
      Cloud moved;
      pcl::transformPointCloud(*source_full, moved, T.cast<float>());
      pcl_wgicp::common::writeFileAtomically(out, [&](const std::string& tmp) {
        return pcl::io::savePCDFileBinary(tmp, moved) >= 0;
      });
      std::printf("wrote %s (full-resolution source in the target frame)\n",
                  out.c_str());
    }
    return reg.hasConverged() ? 0 : 2;
  } catch (const std::exception& e) {
    failWith(e.what());
  }
}
