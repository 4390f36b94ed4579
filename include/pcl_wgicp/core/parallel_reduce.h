/**
 * Deterministic parallel reduction: the range is cut into fixed-size blocks,
 * each block is accumulated on its own (in parallel, common::parallelFor), and the
 * block results are summed in block order. The result is therefore bit-identical for
 * any number of threads.
 */
#pragma once

#include <pcl_wgicp/common/parallel.h>

#include <algorithm>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

/** \brief Sum over [0, n) of per-block partial results.
 * \param[in] n range size
 * \param[in] threads threads (>= 1)
 * \param[in] zero the neutral accumulator
 * \param[in] accumulate callable (begin, end, Acc&) adding the block's terms
 * \param[in] block block size; results depend on it, never on threads
 */
template <typename Acc, typename Accumulate>
Acc
deterministicReduce(
    int n, int threads, const Acc& zero, Accumulate&& accumulate, int block = 256)
{
  const int num_blocks = (n + block - 1) / block;
  std::vector<Acc> partial(static_cast<std::size_t>(num_blocks), zero);
  common::parallelFor(num_blocks, threads, [&](int b) {
    accumulate(b * block, std::min(n, (b + 1) * block), partial[b]);
  });
  Acc total = zero;
  for (const Acc& p : partial)
    total += p;
  return total;
}

} // namespace core
} // namespace pcl_wgicp
