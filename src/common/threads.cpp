#include <pcl_wgicp/common/threads.h>

#include <algorithm>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace pcl_wgicp
{
namespace common
{

int
resolveThreadCount(int requested)
{
  if (requested > 0)
    return requested;
#ifdef _OPENMP
  return std::max(1, omp_get_max_threads());
#else
  return 1;
#endif
}

} // namespace common
} // namespace pcl_wgicp
