// WeightedGeneralizedIterativeClosestPoint against
// pcl::GeneralizedIterativeClosestPoint on the real outdoor pair: total, preprocessing
// (trees + covariances) and alignment timed separately, 1 and 2 threads; scaling with
// the number of points; alignment time against the rejection ratio.
//
//   build/bench/bench_registration --benchmark_repetitions=5
//   --benchmark_report_aggregates_only=true
#include <pcl_wgicp/wgicp.h>

#include <pcl/filters/random_sample.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/registration/gicp.h>

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <map>
#include <random>
#include <string>

namespace
{

using PointT = pcl::PointXYZ;
using Cloud = pcl::PointCloud<PointT>;
using WGICP = pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<PointT, PointT>;

std::string
dataDir()
{
  const char* env = std::getenv("PCL_WGICP_DATA_DIR");
  return env ? env : PCL_WGICP_DATA_DIR;
}

Cloud::Ptr
loadRaw(const std::string& name)
{
  Cloud::Ptr raw(new Cloud);
  if (pcl::io::loadPCDFile(dataDir() + "/outdoor_pair/" + name, *raw) != 0)
    raw->clear();
  return raw;
}

struct Pair {
  Cloud::Ptr source, target;
};

const Pair&
rawPair()
{
  static const Pair p{ loadRaw("251371071.pcd"), loadRaw("251370668.pcd") };
  return p;
}

/** The pair at a voxel size in millimetres (cached). */
const Pair&
voxelPair(int voxel_mm)
{
  static std::map<int, Pair> cache;
  auto it = cache.find(voxel_mm);
  if (it != cache.end())
    return it->second;
  Pair p{ Cloud::Ptr(new Cloud), Cloud::Ptr(new Cloud) };
  pcl::VoxelGrid<PointT> grid;
  const float leaf = voxel_mm / 1000.0f;
  grid.setLeafSize(leaf, leaf, leaf);
  grid.setInputCloud(rawPair().source);
  grid.filter(*p.source);
  grid.setInputCloud(rawPair().target);
  grid.filter(*p.target);
  return cache.emplace(voxel_mm, p).first->second;
}

/** The raw pair randomly subsampled to n points per cloud (cached). */
const Pair&
sizedPair(int n)
{
  static std::map<int, Pair> cache;
  auto it = cache.find(n);
  if (it != cache.end())
    return it->second;
  const Pair& fine = rawPair();
  Pair p{ Cloud::Ptr(new Cloud), Cloud::Ptr(new Cloud) };
  pcl::RandomSample<PointT> sample;
  sample.setSample(static_cast<unsigned>(n));
  sample.setSeed(42);
  sample.setInputCloud(fine.source);
  sample.filter(*p.source);
  sample.setInputCloud(fine.target);
  sample.filter(*p.target);
  return cache.emplace(n, p).first->second;
}

bool
noData(benchmark::State& state)
{
  if (rawPair().source->empty()) {
    state.SkipWithError("outdoor_pair data not found (set PCL_WGICP_DATA_DIR)");
    return true;
  }
  return false;
}

void
setPoints(benchmark::State& state, const Pair& p)
{
  state.counters["points"] = static_cast<double>(p.source->size());
}

// ---- pcl::GeneralizedIterativeClosestPoint (single-threaded in PCL 1.13)

void
BM_PclGicpTotal(benchmark::State& state)
{
  if (noData(state))
    return;
  const Pair& p = voxelPair(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    pcl::GeneralizedIterativeClosestPoint<PointT, PointT> reg;
    reg.setInputSource(p.source);
    reg.setInputTarget(p.target);
    Cloud out;
    reg.align(out);
    benchmark::DoNotOptimize(reg.getFinalTransformation());
  }
  setPoints(state, p);
}

void
BM_PclGicpAlign(benchmark::State& state)
{
  if (noData(state))
    return;
  const Pair& p = voxelPair(static_cast<int>(state.range(0)));
  // Covariances computed once (pcl's own formula); only the alignment is timed.
  WGICP cov;
  cov.setInputSource(p.source);
  cov.setInputTarget(p.target);
  Cloud out;
  cov.align(out);
  for (auto _ : state) {
    pcl::GeneralizedIterativeClosestPoint<PointT, PointT> reg;
    reg.setInputSource(p.source);
    reg.setInputTarget(p.target);
    reg.setSourceCovariances(cov.getSourceCovariances());
    reg.setTargetCovariances(cov.getTargetCovariances());
    reg.align(out);
    benchmark::DoNotOptimize(reg.getFinalTransformation());
  }
  setPoints(state, p);
}

// ---- ours

void
BM_WgicpTotal(benchmark::State& state)
{
  if (noData(state))
    return;
  const Pair& p = voxelPair(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    WGICP reg;
    reg.setNumberOfThreads(static_cast<unsigned>(state.range(1)));
    reg.setInputSource(p.source);
    reg.setInputTarget(p.target);
    Cloud out;
    reg.align(out);
    benchmark::DoNotOptimize(reg.getFinalTransformation());
  }
  setPoints(state, p);
}

void
BM_WgicpPreprocess(benchmark::State& state)
{
  if (noData(state))
    return;
  const Pair& p = voxelPair(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    WGICP reg;
    reg.setNumberOfThreads(static_cast<unsigned>(state.range(1)));
    reg.setMaximumIterations(0); // trees and covariances only
    reg.setInputSource(p.source);
    reg.setInputTarget(p.target);
    Cloud out;
    reg.align(out);
    benchmark::DoNotOptimize(reg.getSourceCovariances());
  }
  setPoints(state, p);
}

void
BM_WgicpAlign(benchmark::State& state)
{
  if (noData(state))
    return;
  const Pair& p = voxelPair(static_cast<int>(state.range(0)));
  WGICP reg;
  reg.setNumberOfThreads(static_cast<unsigned>(state.range(1)));
  reg.setInputSource(p.source);
  reg.setInputTarget(p.target);
  Cloud out;
  reg.align(out); // trees and covariances are cached from here on
  for (auto _ : state) {
    reg.align(out);
    benchmark::DoNotOptimize(reg.getFinalTransformation());
  }
  setPoints(state, p);
}

void
BM_WgicpScaling(benchmark::State& state)
{
  if (noData(state))
    return;
  const Pair& p = sizedPair(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    WGICP reg;
    reg.setNumberOfThreads(1);
    reg.setInputSource(p.source);
    reg.setInputTarget(p.target);
    Cloud out;
    reg.align(out);
    benchmark::DoNotOptimize(reg.getFinalTransformation());
  }
  setPoints(state, p);
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(p.source->size()));
}

/** n weights uniform in [0, 1), drawn from rng. */
std::vector<float>
randomWeights(std::size_t n, std::mt19937& rng)
{
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::vector<float> w(n);
  for (auto& x : w)
    x = u(rng);
  return w;
}

void
BM_WgicpRejection(benchmark::State& state)
{
  if (noData(state))
    return;
  const Pair& p = voxelPair(250);
  std::mt19937 rng(3);
  const std::vector<float> ws = randomWeights(p.source->size(), rng);
  const std::vector<float> wt = randomWeights(p.target->size(), rng);
  WGICP reg;
  reg.setNumberOfThreads(1);
  reg.setInputSource(p.source);
  reg.setInputTarget(p.target);
  reg.setSourceWeights(ws);
  reg.setTargetWeights(wt);
  reg.setRejectionRatio(state.range(0) / 100.0);
  Cloud out;
  reg.align(out);
  for (auto _ : state) {
    reg.align(out);
    benchmark::DoNotOptimize(reg.getFinalTransformation());
  }
  state.counters["active_source"]
      = static_cast<double>(reg.getActiveSourceIndices().size());
}

/** The frame-to-frame loop over the pair's two clouds, alternating:
 * swapSourceAndTarget() makes the last source the next target, so each frame builds
 * only its own tree and covariances. With weights (ws for the source cloud, wt for the
 * target), each new frame brings its own and the registration rejects the given ratio.
 */
void
swapLoop(benchmark::State& state,
         const Pair& p,
         unsigned threads,
         double ratio = 0.0,
         const std::vector<float>* ws = nullptr,
         const std::vector<float>* wt = nullptr)
{
  WGICP reg;
  reg.setNumberOfThreads(threads);
  reg.setRejectionRatio(ratio);
  reg.setInputSource(p.source);
  reg.setInputTarget(p.target);
  if (ws && wt) {
    reg.setSourceWeights(*ws);
    reg.setTargetWeights(*wt);
  }
  Cloud out;
  reg.align(out);
  bool next_is_target = true;
  for (auto _ : state) {
    reg.swapSourceAndTarget();
    reg.setInputSource(next_is_target ? p.target : p.source);
    if (ws && wt)
      reg.setSourceWeights(next_is_target ? *wt : *ws);
    next_is_target = !next_is_target;
    reg.align(out);
    benchmark::DoNotOptimize(reg.getFinalTransformation());
  }
  setPoints(state, p);
}

// An odometry loop over alternating frames (compare with BM_WgicpTotal, which prepares
// both clouds).
void
BM_WgicpSwapOdometry(benchmark::State& state)
{
  if (noData(state))
    return;
  swapLoop(state,
           voxelPair(static_cast<int>(state.range(0))),
           static_cast<unsigned>(state.range(1)));
}

// The same loop with random weights and rejection: each new frame computes the k = 20
// covariances of its kept points only, so the frame time falls with the ratio (the
// learned pipeline's second stage).
void
BM_WgicpSwapRejection(benchmark::State& state)
{
  if (noData(state))
    return;
  const Pair& p = voxelPair(static_cast<int>(state.range(0)));
  std::mt19937 rng(3);
  const std::vector<float> ws = randomWeights(p.source->size(), rng);
  const std::vector<float> wt = randomWeights(p.target->size(), rng);
  swapLoop(state,
           p,
           static_cast<unsigned>(state.range(2)),
           state.range(1) / 100.0,
           &ws,
           &wt);
}

} // namespace

BENCHMARK(BM_PclGicpTotal)
    ->ArgName("voxel_mm")
    ->Arg(250)
    ->Arg(500)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PclGicpAlign)
    ->ArgName("voxel_mm")
    ->Arg(250)
    ->Arg(500)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WgicpTotal)
    ->ArgNames({ "voxel_mm", "threads" })
    ->ArgsProduct({ { 250, 500 }, { 1, 2 } })
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WgicpPreprocess)
    ->ArgNames({ "voxel_mm", "threads" })
    ->ArgsProduct({ { 250, 500 }, { 1, 2 } })
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WgicpAlign)
    ->ArgNames({ "voxel_mm", "threads" })
    ->ArgsProduct({ { 250, 500 }, { 1, 2 } })
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WgicpScaling)
    ->ArgName("points")
    ->Arg(5000)
    ->Arg(10000)
    ->Arg(20000)
    ->Arg(40000)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WgicpRejection)
    ->ArgName("reject_pct")
    ->Arg(0)
    ->Arg(25)
    ->Arg(50)
    ->Arg(75)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WgicpSwapOdometry)
    ->ArgNames({ "voxel_mm", "threads" })
    ->ArgsProduct({ { 250, 500 }, { 1, 2 } })
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_WgicpSwapRejection)
    ->ArgNames({ "voxel_mm", "reject_pct", "threads" })
    ->ArgsProduct({ { 500 }, { 0, 25, 50, 75 }, { 1, 2 } })
    ->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
