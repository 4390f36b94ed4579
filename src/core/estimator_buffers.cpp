// core/estimator_buffers.h: the per-thread spare slot.
#include <pcl_wgicp/core/estimator_buffers.h>

#include <utility>

namespace pcl_wgicp
{
namespace core
{
namespace
{

EstimatorBuffers&
spare()
{
  thread_local EstimatorBuffers buffers;
  return buffers;
}

} // namespace

void
keepSpareEstimatorBuffers(EstimatorBuffers&& buffers)
{
  spare() = std::move(buffers);
}

EstimatorBuffers
takeSpareEstimatorBuffers()
{
  EstimatorBuffers out = std::move(spare());
  spare() = EstimatorBuffers();
  return out;
}

} // namespace core
} // namespace pcl_wgicp
