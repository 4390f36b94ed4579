// core/estimator_buffers.h: the per-thread spare slot.
#include <pcl_wgicp/core/estimator_buffers.h>

#include <utility>

namespace pcl_wgicp
{
namespace core
{
namespace
{

// An estimator destroyed while its thread (or the program) ends, after the slot was
// destroyed, keeps nothing: the flag is trivially destructible and outlives the slot.
bool&
slotGone()
{
  thread_local bool gone = false;
  return gone;
}

struct Slot {
  EstimatorBuffers buffers;
  ~Slot()
  {
    slotGone() = true;
  }
};

EstimatorBuffers&
spare()
{
  thread_local Slot slot;
  return slot.buffers;
}

} // namespace

void
keepSpareEstimatorBuffers(EstimatorBuffers&& buffers)
{
  if (!slotGone())
    spare() = std::move(buffers);
}

EstimatorBuffers
takeSpareEstimatorBuffers()
{
  if (slotGone())
    return EstimatorBuffers();
  EstimatorBuffers out = std::move(spare());
  spare() = EstimatorBuffers();
  return out;
}

} // namespace core
} // namespace pcl_wgicp
