// parallelFor on oneTBB: one task arena per calling thread and thread count, so
// concurrent callers never queue behind each other's arena slots. With
// PCL_WGICP_PARALLEL_OPENMP (CMake option, for the ThreadSanitizer build only) the same
// loops run on OpenMP, whose synchronisation TSan sees through libarcher.
#include <pcl_wgicp/common/parallel.h>

#ifdef PCL_WGICP_PARALLEL_OPENMP

namespace pcl_wgicp
{
namespace common
{

void
parallelForTasks(int tasks, int threads, void (*call)(void*, int), void* context)
{
#pragma omp parallel for num_threads(threads > 1 ? threads : 1) schedule(dynamic, 1)
  for (int t = 0; t < tasks; ++t)
    call(context, t);
}

} // namespace common
} // namespace pcl_wgicp

#else

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <map>
#include <memory>

namespace pcl_wgicp
{
namespace common
{
namespace
{

tbb::task_arena&
arenaFor(int threads)
{
  thread_local std::map<int, std::unique_ptr<tbb::task_arena>> arenas;
  std::unique_ptr<tbb::task_arena>& arena = arenas[threads];
  if (!arena)
    arena = std::make_unique<tbb::task_arena>(threads);
  return *arena;
}

} // namespace

void
parallelForTasks(int tasks, int threads, void (*call)(void*, int), void* context)
{
  if (tasks <= 0)
    return;
  if (threads <= 1 || tasks == 1) {
    for (int t = 0; t < tasks; ++t)
      call(context, t);
    return;
  }
  // Grain 1: the callers' tasks are already blocks of points.
  const auto run = [&] {
    tbb::parallel_for(
        tbb::blocked_range<int>(0, tasks, 1),
        [&](const tbb::blocked_range<int>& r) {
          for (int t = r.begin(); t != r.end(); ++t)
            call(context, t);
        },
        tbb::simple_partitioner());
  };
  arenaFor(threads).execute(run);
}

} // namespace common
} // namespace pcl_wgicp

#endif
