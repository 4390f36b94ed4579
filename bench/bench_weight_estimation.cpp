// The whole PointWeightEstimation (kd-tree, k = 20 covariances, features, network)
// against pcl::NormalEstimation with k = 20 on the same 10k-point lidar cloud.
// Target: PointWeightEstimation <= 0.5x NormalEstimation.
//
// Model loading once per process: a fresh estimator per cloud that loads the shipped
// model by name (setModel(path), served by core::loadModelCached) against one reused
// estimator. Target: fresh <= 1.1x reused. BM_FreshEstimatorUncachedModel reads and
// validates the file every time (core::loadModel), the cost the cache removes.
//
// The cloud is every 12th point of the real KITTI scan
// $PCL_WGICP_DATA_DIR/kitti_bin_frames/000000.bin (10k points); without the data
// a synthetic street of 10k points stands in (the output says which).
#include <pcl_wgicp/core/point_features.h>
#include <pcl_wgicp/model_path.h>
#include <pcl_wgicp/point_weight_estimation.h>

#include <benchmark/benchmark.h>
#include <pcl/features/normal_3d.h>
#include <pcl/search/kdtree.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

namespace
{

constexpr std::size_t kPoints = 10000;

pcl::PointCloud<pcl::PointXYZ>::Ptr
loadCloud(std::string& label)
{
  const char* env = std::getenv("PCL_WGICP_DATA_DIR");
  const std::filesystem::path path
      = std::filesystem::path(env ? env : PCL_WGICP_DATA_DIR)
        / "kitti_bin_frames/000000.bin";
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  std::ifstream in(path, std::ios::binary);
  std::vector<float> raw;
  if (in) {
    raw.assign(std::filesystem::file_size(path) / sizeof(float), 0.0f);
    in.read(reinterpret_cast<char*>(raw.data()),
            static_cast<std::streamsize>(raw.size() * sizeof(float)));
  }
  const std::size_t total = raw.size() / 4;
  if (total >= kPoints) {
    const std::size_t stride = total / kPoints;
    for (std::size_t i = 0; i < kPoints; ++i)
      cloud->push_back(pcl::PointXYZ(
          raw[4 * i * stride], raw[4 * i * stride + 1], raw[4 * i * stride + 2]));
    label = "kitti_bin_frames/000000.bin, every " + std::to_string(stride) + "th point";
    return cloud;
  }
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (std::size_t i = 0; i < kPoints; ++i) {
    if (i % 3 == 0) // wall
      cloud->push_back(pcl::PointXYZ(8.0f, 20.0f * u(rng), 2.0f * u(rng)));
    else // ground
      cloud->push_back(pcl::PointXYZ(30.0f * u(rng), 30.0f * u(rng), -1.7f));
  }
  label = "synthetic street (data not found at " + path.string() + ")";
  return cloud;
}

const pcl::PointCloud<pcl::PointXYZ>::Ptr&
cloud()
{
  static std::string label;
  static const pcl::PointCloud<pcl::PointXYZ>::Ptr c = loadCloud(label);
  static const bool printed = [] {
    std::fprintf(stderr, "cloud: %zu points from %s\n", c->size(), label.c_str());
    return true;
  }();
  (void)printed;
  return c;
}

/** A random network on the features of neighbourhood 0 (k nearest) or 1 (cells). */
pcl_wgicp::core::Model
benchModel(std::int64_t neighbourhood)
{
  pcl_wgicp::core::WeightNetwork<double> net;
  net.initialize(7);
  return pcl_wgicp::core::makeModel(
      net,
      pcl_wgicp::core::pointFeatureNames(
          false,
          neighbourhood == 1 ? pcl_wgicp::core::FeatureNeighbourhood::cells
                             : pcl_wgicp::core::FeatureNeighbourhood::nearest));
}

/** The estimator alone: a nearest-neighbour model (k-NN search and the k = 20
 * covariances of every point, handed to the registration) against a cell model (the
 * first stage only; the registration then computes the kept points' covariances). */
void
BM_PointWeightEstimation(benchmark::State& state)
{
  pcl_wgicp::PointWeightEstimation<pcl::PointXYZ> est;
  est.setModel(benchModel(state.range(1)));
  est.setKSearch(20);
  est.setNumberOfThreads(static_cast<unsigned>(state.range(0)));
  est.setInputCloud(cloud());
  pcl::PointCloud<pcl_wgicp::PointWeight> out;
  est.compute(out); // warm-up
  for (auto _ : state) {
    est.compute(out); // builds its kd-tree every time
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kPoints));
}
BENCHMARK(BM_PointWeightEstimation)
    ->ArgNames({ "threads", "cells" })
    ->ArgsProduct({ { 1, 2 }, { 0, 1 } })
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

void
BM_PclNormalEstimationK20(benchmark::State& state)
{
  pcl::PointCloud<pcl::Normal> normals;
  for (auto _ : state) {
    // A fresh estimator and tree per cloud, as PointWeightEstimation builds its own.
    pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
    ne.setSearchMethod(pcl::search::KdTree<pcl::PointXYZ>::Ptr(
        new pcl::search::KdTree<pcl::PointXYZ>));
    ne.setKSearch(20);
    ne.setInputCloud(cloud());
    ne.compute(normals);
    benchmark::DoNotOptimize(normals.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kPoints));
}
BENCHMARK(BM_PclNormalEstimationK20)->UseRealTime()->Unit(benchmark::kMillisecond);

void
BM_ReusedEstimator(benchmark::State& state)
{
  pcl_wgicp::PointWeightEstimation<pcl::PointXYZ> est;
  est.setModel(std::string()); // the shipped default model
  est.setInputCloud(cloud());
  pcl::PointCloud<pcl_wgicp::PointWeight> out;
  est.compute(out); // warm-up
  for (auto _ : state) {
    est.compute(out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kPoints));
}
BENCHMARK(BM_ReusedEstimator)->UseRealTime()->Unit(benchmark::kMillisecond);

void
BM_FreshEstimatorPerCloud(benchmark::State& state)
{
  pcl::PointCloud<pcl_wgicp::PointWeight> out;
  for (auto _ : state) {
    pcl_wgicp::PointWeightEstimation<pcl::PointXYZ> est;
    est.setModel(std::string()); // cached after the first load
    est.setInputCloud(cloud());
    est.compute(out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kPoints));
}
BENCHMARK(BM_FreshEstimatorPerCloud)->UseRealTime()->Unit(benchmark::kMillisecond);

void
BM_FreshEstimatorUncachedModel(benchmark::State& state)
{
  const std::string path = pcl_wgicp::resolveModelPath();
  pcl::PointCloud<pcl_wgicp::PointWeight> out;
  for (auto _ : state) {
    pcl_wgicp::PointWeightEstimation<pcl::PointXYZ> est;
    est.setModel(pcl_wgicp::core::loadModel(path)); // the file read every time
    est.setInputCloud(cloud());
    est.compute(out);
    benchmark::DoNotOptimize(out.data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kPoints));
}
BENCHMARK(BM_FreshEstimatorUncachedModel)->UseRealTime()->Unit(benchmark::kMillisecond);

} // namespace

BENCHMARK_MAIN();
