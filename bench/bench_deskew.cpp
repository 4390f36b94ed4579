// Deskewing one raw revolution (core/deskew.h): a simulated full-resolution
// HDL-64E-like sweep (~120k points), each point moved to the reference time with the
// constant-velocity screw: by its azimuth, and by a per-point time (as from a time
// field). Its share of a frame: the odometry's frame time at 0.5 m voxels is ~25-30 ms
// (docs/RESULTS.md).
//
//   build/bench/bench_deskew --benchmark_repetitions=5
//   --benchmark_report_aggregates_only
#include <pcl_wgicp/core/deskew.h>
#include <pcl_wgicp/sim/lidar_simulator.h>

#include <Eigen/Geometry>

#include <benchmark/benchmark.h>

#include <vector>

namespace
{

using namespace pcl_wgicp;
using CloudI = pcl::PointCloud<pcl::PointXYZI>;

const CloudI&
sweep()
{
  static const CloudI::Ptr scan = [] {
    LidarSimulatorParameters p;
    p.sweep_period = 0.1;
    const LidarSimulator sim(LidarSimulator::builtinPath(3), p);
    return sim.simulateFrame(1).cloud;
  }();
  return *scan;
}

Eigen::Matrix4d
motion()
{
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>()
      = Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T(0, 3) = 0.9; // 9 m/s at 10 Hz
  return T;
}

void
BM_DeskewByAzimuth(benchmark::State& state)
{
  const CloudI& raw = sweep();
  CloudI out;
  for (auto _ : state) {
    const core::SweepMotion m(motion(), 0.1);
    out = raw;
    for (auto& p : out)
      m.apply(p.x, p.y, p.z);
    benchmark::DoNotOptimize(out.points.data());
  }
  state.counters["points"] = static_cast<double>(raw.size());
}

void
BM_DeskewByTimeField(benchmark::State& state)
{
  const CloudI& raw = sweep();
  const core::SweepModel kitti;
  std::vector<float> tau;
  for (const auto& p : raw)
    tau.push_back(static_cast<float>(core::sweepTime(p.x, p.y, kitti)));
  CloudI out;
  for (auto _ : state) {
    const core::SweepMotion m(motion(), 0.1);
    out = raw;
    for (std::size_t i = 0; i < out.size(); ++i)
      m.applyAt(tau[i], out[i].x, out[i].y, out[i].z);
    benchmark::DoNotOptimize(out.points.data());
  }
  state.counters["points"] = static_cast<double>(raw.size());
}

} // namespace

BENCHMARK(BM_DeskewByAzimuth)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DeskewByTimeField)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
