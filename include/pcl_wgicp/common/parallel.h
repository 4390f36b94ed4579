/**
 * The library's one way to run a loop on several threads.
 *
 * Tasks go to a work-stealing pool (oneTBB): the calling thread takes part, helpers
 * that find no work sleep instead of spinning, and a task is only waited for once a
 * thread has started it. On a machine whose other cores are busy a call therefore
 * degrades to about the one-thread time instead of waiting for a helper that the
 * operating system has not scheduled (an OpenMP team waits for every member at the
 * end of each region; see docs/BENCHMARKS.md, "A busy core").
 */
#pragma once

#include <type_traits>

namespace pcl_wgicp
{
namespace common
{

/** \brief The untyped entry behind parallelFor: call(context, task) for every task. */
void parallelForTasks(int tasks, int threads, void (*call)(void*, int), void* context);

/** \brief Call body(task) once for every task in [0, tasks), on at most `threads`
 * threads; returns when all calls have returned.
 *
 * With threads <= 1 or a single task the calls run on the calling thread, in order.
 * Which thread runs a task, and in which order, is not specified: results must not
 * depend on it (give each task its own output slot, then combine in task order).
 * Calls may be nested and may come from several user threads at once. Nothing is
 * allocated per call.
 * \param[in] tasks number of tasks (nothing happens when <= 0)
 * \param[in] threads the most threads to use, the caller included (already resolved:
 *            see resolveThreadCount)
 * \param[in] body callable as body(int), called concurrently for different tasks;
 *            must not throw */
template <typename Body>
void
parallelFor(int tasks, int threads, Body&& body)
{
  using B = std::remove_reference_t<Body>;
  parallelForTasks(
      tasks,
      threads,
      [](void* context, int task) { (*static_cast<B*>(context))(task); },
      const_cast<void*>(static_cast<const void*>(&body)));
}

} // namespace common
} // namespace pcl_wgicp
