// WeightNetwork::backward: gradients through the last forward pass, block by block,
// reduced in block order so the result does not depend on the thread count.
#include <pcl_wgicp/common/parallel.h>
#include <pcl_wgicp/core/weight_network.h>

#include "network_kernels.h"

#include <stdexcept>

namespace pcl_wgicp
{
namespace core
{

using kernels::blockRange;
using kernels::BlockRange;
using kernels::leakyBackward;
using kernels::product;

template <typename Scalar>
void
WeightNetwork<Scalar>::backward(const Eigen::Ref<const Vector>& dL_dw,
                                Vector& dL_dparams,
                                Matrix* dL_dinputs)
{
  if (!has_forward_)
    throw std::logic_error(
        "pcl_wgicp::core::WeightNetwork::backward: call forward() first (the "
        "parameters or standardisation changed since, or it never ran)");
  if (dL_dw.size() != n_)
    throw std::invalid_argument("pcl_wgicp::core::WeightNetwork::backward: "
                                + std::to_string(dL_dw.size())
                                + " output gradients for the " + std::to_string(n_)
                                + " points of the last forward()");
  if (!dL_dw.allFinite())
    throw std::invalid_argument(
        "pcl_wgicp::core::WeightNetwork::backward: non-finite output gradient");
  const Eigen::Index n = n_;
  const Eigen::Index num_params = architecture_.numParameters();
  dL_dparams.resize(num_params);
  if (dL_dinputs)
    dL_dinputs->resize(architecture_.input_dim, n);
  if (n == 0) {
    dL_dparams.setZero();
    return;
  }

  const int p = architecture_.numPointLayers();
  const int layers = architecture_.numLayers();
  const Eigen::Index c = architecture_.globalFeatureSize();
  const Scalar slope = static_cast<Scalar>(architecture_.leaky_slope);
  const Eigen::Index blocks = (n + kBlockSize - 1) / kBlockSize;
  const Eigen::Index capacity_blocks = capacity_ / kBlockSize;
  if (block_gradients_.cols() != capacity_blocks) {
    for (int l = 0; l < layers; ++l)
      deltas_[l].resize(architecture_.layerOutputSize(l), capacity_);
    local_grad_.resize(c, capacity_);
    block_gradients_.resize(num_params, capacity_blocks);
    block_global_grad_.resize(c, capacity_blocks);
    global_grad_.resize(c);
  }

  // W^T of every layer, so that dX = W^T dY is a product with contiguous columns.
  for (int l = 0; l < layers; ++l)
    transposed_weights_[l] = layerWeights(l).transpose();

  const int threads = resolvedThreads();

  const auto grad_w = [&](Eigen::Index b, int l) {
    return Eigen::Map<Matrix>(block_gradients_.col(b).data()
                                  + architecture_.weightOffset(l),
                              architecture_.layerOutputSize(l),
                              architecture_.layerInputSize(l));
  };
  const auto grad_b = [&](Eigen::Index b, int l) {
    return Eigen::Map<Vector>(block_gradients_.col(b).data()
                                  + architecture_.biasOffset(l),
                              architecture_.layerOutputSize(l));
  };

  // From dL/dw back to dL/dh_i (local) and this block's share of dL/dg.
  const auto head_backward = [&](Eigen::Index b) {
    const BlockRange r = blockRange(b, kBlockSize, n);
    auto d_out = deltas_[layers - 1].middleCols(r.start, r.size);
    d_out = dL_dw.segment(r.start, r.size).transpose();
    nn::sigmoidBackward<Scalar>(activations_[layers - 1].middleCols(r.start, r.size),
                                d_out);
    for (int l = layers - 1; l > p; --l) {
      const auto in = activations_[l - 1].middleCols(r.start, r.size);
      const auto d = deltas_[l].middleCols(r.start, r.size);
      auto d_in = deltas_[l - 1].middleCols(r.start, r.size);
      product<Scalar>(d, in, true, nullptr, grad_w(b, l));
      grad_b(b, l).noalias() = d.rowwise().sum();
      product<Scalar>(transposed_weights_[l], d, false, nullptr, d_in);
      leakyBackward<Scalar>(in, d_in, slope);
    }
    const auto d = deltas_[p].middleCols(r.start, r.size);
    const auto local = activations_[p - 1].middleCols(r.start, r.size);
    auto gw = grad_w(b, p);
    auto gb = grad_b(b, p);
    gb.noalias() = d.rowwise().sum();
    product<Scalar>(d, local, true, nullptr, gw.leftCols(c));
    gw.rightCols(c).noalias() = gb * global_.transpose();
    product<Scalar>(transposed_weights_[p].topRows(c),
                    d,
                    false,
                    nullptr,
                    local_grad_.middleCols(r.start, r.size));
    block_global_grad_.col(b).noalias() = globalHeadWeights().transpose() * gb;
  };

  // From dL/dh_i (local + max-pool) back to the inputs.
  const auto point_backward = [&](Eigen::Index b) {
    const BlockRange r = blockRange(b, kBlockSize, n);
    auto d_top = deltas_[p - 1].middleCols(r.start, r.size);
    d_top = local_grad_.middleCols(r.start, r.size);
    leakyBackward<Scalar>(
        activations_[p - 1].middleCols(r.start, r.size), d_top, slope);
    for (int l = p - 1; l >= 0; --l) {
      const auto d = deltas_[l].middleCols(r.start, r.size);
      if (l == 0) {
        const auto z = standardized_.middleCols(r.start, r.size);
        product<Scalar>(d, z, true, nullptr, grad_w(b, 0));
        grad_b(b, 0).noalias() = d.rowwise().sum();
        if (dL_dinputs) {
          auto dx = dL_dinputs->middleCols(r.start, r.size);
          product<Scalar>(transposed_weights_[0], d, false, nullptr, dx);
          dx.array().colwise() *= input_inv_std_.array();
        }
      } else {
        const auto in = activations_[l - 1].middleCols(r.start, r.size);
        auto d_in = deltas_[l - 1].middleCols(r.start, r.size);
        product<Scalar>(d, in, true, nullptr, grad_w(b, l));
        grad_b(b, l).noalias() = d.rowwise().sum();
        product<Scalar>(transposed_weights_[l], d, false, nullptr, d_in);
        leakyBackward<Scalar>(in, d_in, slope);
      }
    }
  };

  common::parallelFor(
      static_cast<int>(blocks), threads, [&](int b) { head_backward(b); });

  global_grad_ = block_global_grad_.col(0);
  for (Eigen::Index b = 1; b < blocks; ++b)
    global_grad_ += block_global_grad_.col(b);
  nn::maxPoolBackward<Scalar>(argmax_, global_grad_, local_grad_.leftCols(n));

  common::parallelFor(
      static_cast<int>(blocks), threads, [&](int b) { point_backward(b); });

  // Sum the block slots in block order: the same sums for any thread count.
  constexpr Eigen::Index kRows = 512;
  const Eigen::Index chunks = (num_params + kRows - 1) / kRows;
  common::parallelFor(static_cast<int>(chunks), threads, [&](int k) {
    const BlockRange r = blockRange(k, kRows, num_params);
    auto out = dL_dparams.segment(r.start, r.size);
    out = block_gradients_.col(0).segment(r.start, r.size);
    for (Eigen::Index b = 1; b < blocks; ++b)
      out += block_gradients_.col(b).segment(r.start, r.size);
  });
}

template void
WeightNetwork<float>::backward(const Eigen::Ref<const Vector>&, Vector&, Matrix*);
template void
WeightNetwork<double>::backward(const Eigen::Ref<const Vector>&, Vector&, Matrix*);

} // namespace core
} // namespace pcl_wgicp
