// Long runs lose nothing: the odometry pipeline over 2,000 simulated full-resolution
// HDL-64E-like scans (~120k points each, 0.5 m voxels, 1.6 km of road) with resident
// memory measured after frame 100 and after the last frame. The simulator and its
// scene are built before the first frame, so any growth is the pipeline's own.
//
// Each case belongs in its own process (peak RSS is process-wide):
//   build/bench/bench_long_run --benchmark_filter='BM_LongRunMemory/2000/0$'
//   build/bench/bench_long_run --benchmark_filter='BM_LongRunMemory/2000/1$'
// Counters: rss_100 / rss_end (current resident MiB), peak_100 / peak_end (peak
// resident MiB), end_over_100 (rss_end / rss_100), ms_per_frame (simulation
// excluded). PCL_WGICP_BENCH_TRACE=1 prints the three every 100 frames.
#include <pcl_wgicp/model_path.h>
#include <pcl_wgicp/odometry/odometry.h>
#include <pcl_wgicp/sim/lidar_simulator.h>

#include <benchmark/benchmark.h>

#include <malloc.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace
{

using namespace pcl_wgicp;
using odometry::Odometry;
using odometry::OdometryOptions;

/** Current resident set in MiB (/proc/self/statm). */
double
residentMiB()
{
  long pages = 0, resident = 0;
  if (std::FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2)
      resident = 0;
    std::fclose(f);
  }
  return static_cast<double>(resident) * static_cast<double>(::sysconf(_SC_PAGESIZE))
         / (1024.0 * 1024.0);
}

/** Bytes the allocator has handed out and not had back, in MiB (every arena when
 * MALLOC_ARENA_MAX=1; else the main arena's). */
double
heapInUseMiB()
{
  const struct mallinfo2 m = mallinfo2();
  return static_cast<double>(m.uordblks + m.hblkhd) / (1024.0 * 1024.0);
}

/** Peak resident set in MiB (getrusage: KiB on Linux). */
double
peakMiB()
{
  rusage usage{};
  ::getrusage(RUSAGE_SELF, &usage);
  return static_cast<double>(usage.ru_maxrss) / 1024.0;
}

constexpr std::size_t kLapFrames = 100;
constexpr double kLapRadius = 30.0; // metres: 1.9 m a frame

/** One lap of a circle, kLapFrames poses; the pose after the last is the first. */
PoseVector
lapPath()
{
  return LidarSimulator::circlePath(
      kLapFrames, kLapRadius, 2.0 * M_PI * kLapRadius / kLapFrames);
}

/** Args: frames; scene 0 = the built-in road (1.6 km for 2,000 frames: every scan is
 * new, their sizes vary with the scenery), 1 = the same lap of kLapFrames scans driven
 * again and again (frame i is scan i mod kLapFrames: what memory does with the same
 * input repeated); pipeline 0 = frame-to-frame with learned weights at 50 % rejection,
 * 1 = scan-to-map (10 keyframes) without weights, 2 = the simulator alone. Two
 * threads. */
void
BM_LongRunMemory(benchmark::State& state)
{
  const auto frames = static_cast<std::size_t>(state.range(0));
  const bool lap = state.range(1) == 1;
  const bool scan_to_map = state.range(2) == 1;
  const bool simulator_only = state.range(2) == 2;
  double rss_100 = 0.0, peak_100 = 0.0, rss_end = 0.0, peak_end = 0.0, ms = 0.0;
  double heap_100 = 0.0, heap_end = 0.0;
  const bool trace = std::getenv("PCL_WGICP_BENCH_TRACE") != nullptr;
  std::size_t failed = 0, points_100 = 0, points_max = 0;
  for (auto _ : state) {
    LidarSimulatorParameters p;
    p.seed = 11;
    const LidarSimulator sim(lap ? lapPath() : LidarSimulator::builtinPath(frames), p);
    OdometryOptions options;
    options.threads = 2;
    if (scan_to_map)
      options.local_map_keyframes = 10;
    else {
      options.model = resolveModelPath();
      options.rejection_ratio = 0.5;
    }
    Odometry<pcl::PointXYZI> odometry(options);
    double seconds = 0.0;
    for (std::size_t i = 0; i < frames; ++i) {
      const auto scan = sim.simulateFrame(lap ? i % kLapFrames : i).cloud;
      const auto start = std::chrono::steady_clock::now();
      if (!simulator_only) {
        const odometry::FrameRecord& record = odometry.addFrame(scan);
        failed += record.converged ? 0 : 1;
        points_max = std::max(points_max, record.points);
        if (i < 100)
          points_100 = points_max;
      }
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
                     .count();
      if (trace && (i + 1) % 100 == 0)
        std::fprintf(stderr,
                     "frame %zu: resident %.1f MiB, peak %.1f MiB, heap %.1f MiB\n",
                     i + 1,
                     residentMiB(),
                     peakMiB(),
                     heapInUseMiB());
      if (i + 1 == 100) {
        rss_100 = residentMiB();
        peak_100 = peakMiB();
        heap_100 = heapInUseMiB();
      }
    }
    rss_end = residentMiB();
    peak_end = peakMiB();
    heap_end = heapInUseMiB();
    ms = 1e3 * seconds / static_cast<double>(frames);
    benchmark::DoNotOptimize(odometry.getPoses());
  }
  state.counters["rss_100"] = rss_100;
  state.counters["rss_end"] = rss_end;
  state.counters["peak_100"] = peak_100;
  state.counters["peak_end"] = peak_end;
  state.counters["end_over_100"] = rss_100 > 0.0 ? rss_end / rss_100 : 0.0;
  state.counters["peak_end_over_100"] = peak_100 > 0.0 ? peak_end / peak_100 : 0.0;
  state.counters["heap_100"] = heap_100;
  state.counters["heap_end"] = heap_end;
  state.counters["ms_per_frame"] = ms;
  state.counters["not_converged"] = static_cast<double>(failed);
  // The largest downsampled scan of the first 100 frames and of the whole run.
  state.counters["points_100"] = static_cast<double>(points_100);
  state.counters["points_max"] = static_cast<double>(points_max);
}
BENCHMARK(BM_LongRunMemory)
    ->ArgNames({ "frames", "lap", "pipeline" })
    ->Args({ 2000, 0, 0 })
    ->Args({ 2000, 0, 1 })
    ->Args({ 2000, 0, 2 })
    ->Args({ 2000, 1, 0 })
    ->Args({ 2000, 1, 1 })
    ->Args({ 2000, 1, 2 })
    ->Iterations(1)
    ->Unit(benchmark::kSecond);

} // namespace

BENCHMARK_MAIN();
