// The mapping on a simulated loop of full-resolution HDL-64E-like scans (~120k points,
// 0.5 m voxels): the whole mapper per frame (scan-to-map odometry, descriptors, loop
// verification, pose graph), and its parts: one Scan Context with a query against 1,000
// keyframes, one loop verification, one pose-graph solve of 1,000 keyframes with 200
// loops.
//
//   build/bench/bench_mapping --benchmark_repetitions=3
//   --benchmark_report_aggregates_only
#include <pcl_wgicp/common/voxel_downsample.h>
#include <pcl_wgicp/mapping/mapper.h>
#include <pcl_wgicp/mapping/pose_graph.h>
#include <pcl_wgicp/sim/lidar_simulator.h>

#include <pcl/common/transforms.h>

#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <random>
#include <vector>

namespace
{

using namespace pcl_wgicp;
using CloudI = pcl::PointCloud<pcl::PointXYZI>;

constexpr double kRadius = 60.0;
constexpr double kStep = 2.0;
constexpr std::size_t kFrames = 220; // one lap is 189 frames: 31 revisit the start

struct Loop {
  std::vector<CloudI::Ptr> scans;
  PoseVector truth;
};

const Loop&
loop()
{
  static const Loop l = [] {
    LidarSimulatorParameters p; // full resolution: 64 beams x 2118 columns
    p.seed = 7;
    const LidarSimulator sim(LidarSimulator::circlePath(kFrames, kRadius, kStep), p);
    Loop out;
    const Eigen::Matrix4d first_inverse = sim.getPoses().front().inverse();
    for (std::size_t i = 0; i < sim.size(); ++i) {
      out.scans.push_back(sim.simulateFrame(i).cloud);
      out.truth.push_back(first_inverse * sim.getPoses()[i]);
    }
    return out;
  }();
  return l;
}

/** The whole mapper over the loop; time per frame. Arg: threads. */
void
BM_MapperPerFrame(benchmark::State& state)
{
  const Loop& l = loop();
  std::size_t loops = 0;
  double ms = 0.0;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    mapping::MappingOptions options;
    options.odometry.threads = static_cast<int>(state.range(0));
    mapping::Mapper mapper(options);
    for (const auto& scan : l.scans)
      mapper.addFrame(scan);
    mapper.optimize();
    loops = mapper.numAcceptedLoops();
    ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now()
                                                   - start)
             .count();
  }
  state.counters["ms_per_frame"] = ms / static_cast<double>(kFrames);
  state.counters["frames_per_s"] = 1000.0 * static_cast<double>(kFrames) / ms;
  state.counters["loops"] = static_cast<double>(loops);
  state.counters["points_per_scan"] = static_cast<double>(l.scans.front()->size());
}

std::vector<Eigen::Vector3f>
points(const CloudI& cloud)
{
  std::vector<Eigen::Vector3f> out;
  out.reserve(cloud.size());
  for (const auto& p : cloud)
    out.emplace_back(p.x, p.y, p.z);
  return out;
}

/** One descriptor of a downsampled scan and a query among 1,000 keyframes. */
void
BM_ScanContextQuery(benchmark::State& state)
{
  const Loop& l = loop();
  mapping::ScanContextDatabase database;
  std::vector<std::vector<Eigen::Vector3f>> scans;
  for (std::size_t i = 0; i < 100; ++i)
    scans.push_back(points(*common::voxelDownsample<pcl::PointXYZI>(l.scans[i], 0.5)));
  for (std::size_t id = 0; id < 1000; ++id)
    database.add(id, mapping::ScanContext(scans[id % 100]));
  const auto query
      = points(*common::voxelDownsample<pcl::PointXYZI>(l.scans[200], 0.5));
  for (auto _ : state) {
    const mapping::ScanContext descriptor(query);
    benchmark::DoNotOptimize(database.query(descriptor, 1000, 0.3, 2));
  }
}

/** One loop verification: frame 200 against frames 9-15 (its true revisit). */
void
BM_LoopVerification(benchmark::State& state)
{
  const Loop& l = loop();
  const auto query = common::voxelDownsample<pcl::PointXYZI>(l.scans[200], 0.5);
  CloudI::Ptr submap(new CloudI);
  CloudI moved;
  const std::size_t c = 12;
  for (std::size_t j = c - 3; j <= c + 3; ++j) {
    const Eigen::Matrix4d T = l.truth[c].inverse() * l.truth[j];
    pcl::transformPointCloud(*common::voxelDownsample<pcl::PointXYZI>(l.scans[j], 0.5),
                             moved,
                             T.cast<float>());
    *submap += moved;
  }
  submap = common::voxelDownsample<pcl::PointXYZI>(submap, 0.5);
  mapping::LoopVerifier verifier(mapping::LoopClosureOptions(),
                                 static_cast<int>(state.range(0)));
  Eigen::Matrix4d guess = l.truth[c].inverse() * l.truth[200];
  guess(0, 3) += 1.0; // a drifted estimate
  bool accepted = false;
  for (auto _ : state)
    accepted = verifier.verify(query, submap, { guess }, 380.0).accepted;
  state.counters["accepted"] = accepted ? 1.0 : 0.0;
}

/** A pose graph of 1,000 keyframes 1 m apart on a drifting circle, 200 loop edges. */
void
BM_PoseGraphSolve(benchmark::State& state)
{
  const std::size_t n = 1000;
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.01);
  auto pose = [n](std::size_t i) {
    const double a = 2.0 * M_PI * static_cast<double>(i) / static_cast<double>(n);
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>()
        = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    T(0, 3) = 159.0 * std::sin(a);
    T(1, 3) = 159.0 * (1.0 - std::cos(a));
    return T;
  };
  for (auto _ : state) {
    state.PauseTiming();
    mapping::PoseGraph graph;
    Eigen::Matrix4d chained = pose(0);
    graph.addNode(chained);
    for (std::size_t i = 1; i < n; ++i) {
      Eigen::Matrix4d z = pose(i - 1).inverse() * pose(i);
      z(0, 3) += noise(rng);
      z(1, 3) += noise(rng);
      chained = chained * z;
      graph.addNode(chained);
      mapping::PoseGraphEdge e;
      e.from = i - 1;
      e.to = i;
      e.measurement = z;
      e.information = core::Matrix6d::Identity() * 100.0;
      graph.addEdge(e);
    }
    for (std::size_t k = 0; k < 200; ++k) { // loops from the last 200 to the first 200
      mapping::PoseGraphEdge e;
      e.from = k;
      e.to = n - 200 + k;
      e.measurement = pose(e.from).inverse() * pose(e.to);
      e.information = core::Matrix6d::Identity() * 100.0;
      e.robust = true;
      graph.addEdge(e);
    }
    state.ResumeTiming();
    benchmark::DoNotOptimize(graph.optimize());
  }
}

} // namespace

BENCHMARK(BM_MapperPerFrame)
    ->Arg(1)
    ->Arg(2)
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kSecond);
BENCHMARK(BM_ScanContextQuery)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LoopVerification)
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PoseGraphSolve)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
