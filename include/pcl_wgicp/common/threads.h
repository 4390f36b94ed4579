/**
 * The one place a requested thread count is turned into a real one.
 */
#pragma once

namespace pcl_wgicp
{
namespace common
{

/** \brief Threads to use for a request: `requested` when positive, else every thread
 * OpenMP would use (omp_get_max_threads(): OMP_NUM_THREADS or omp_set_num_threads, at
 * least 1; 1 in a build without OpenMP).
 * \param[in] requested 0 (or negative) for "all", else the count */
int resolveThreadCount(int requested);

} // namespace common
} // namespace pcl_wgicp
