// Private to the weight network: the matrix products and the LeakyReLU backward
// step every layer runs, with an AVX-512 kernel for float where the CPU has it.
#pragma once

#include <Eigen/Core>

#include <algorithm>

namespace pcl_wgicp
{
namespace core
{
namespace kernels
{

/** Columns [s, s + len) of block b of n points. */
struct BlockRange {
  Eigen::Index start;
  Eigen::Index size;
};

inline BlockRange
blockRange(Eigen::Index b, Eigen::Index block_size, Eigen::Index n)
{
  const Eigen::Index s = b * block_size;
  return { s, std::min(block_size, n - s) };
}

/** C = A B + bias (transpose_b: C = A B^T + bias); bias may be null. */
template <typename Scalar>
void product(const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& A,
             const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& B,
             bool transpose_b,
             const Scalar* bias,
             Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> C);

/** dA <- dA * LReLU'(.) from the layer output A (nn::leakyReluBackward, vectorised). */
template <typename Scalar>
void leakyBackward(const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& A,
                   Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> dA,
                   Scalar slope);

} // namespace kernels
} // namespace core
} // namespace pcl_wgicp
