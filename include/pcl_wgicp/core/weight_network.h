/**
 * The per-point weight network: a compact PointNet (docs/ARCHITECTURE.md §4).
 *
 *   raw features x_i (D)  --standardise-->  z_i = (x_i - mean) / std
 *   shared point MLP      h_i = LReLU(W_P ... LReLU(W_1 z_i + b_1) ... + b_P)   (C)
 *   max-pool              g   = max_i h_i                                       (C)
 *   head on [h_i | g]     w_i = sigmoid(W_L ... LReLU(W_Q [h_i; g] + b_Q) ... + b_L)
 *
 * Everything is stored points-in-columns (a D x N input, one column per point), so
 * each layer is one GEMM over a block of columns. Points are processed in fixed
 * blocks of kBlockSize columns; common::parallelFor distributes the blocks over
 * threads. Every block writes its own slot of the parameter gradient and the slots are
 * summed in block order, so the results are bit-identical for any number of threads.
 *
 * All buffers live in the network and grow only when a larger cloud arrives: in
 * steady state forward() and backward() allocate nothing (the GEMMs' packing
 * buffers for these sizes are on the stack).
 *
 * Scalar = float is the inference type; Scalar = double is for gradient checks
 * and, if wanted, training.
 */
#pragma once

#include <pcl_wgicp/core/adam.h>
#include <pcl_wgicp/core/network_architecture.h>
#include <pcl_wgicp/core/nn_layers.h>

#include <Eigen/Core>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

/** \brief The PointNet-style weight network with its forward and backward passes.
 *
 * Usage: construct from an architecture (or from a loaded model, see model_io.h),
 * initialize() or setParameters(), setInputStandardization(), then
 * forward(features, weights) with one feature column per point. For training,
 * backward(dL_dw, dL_dparams) right after forward() on the same points.
 */
template <typename Scalar> class WeightNetwork
{
public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using IndexVector = Eigen::Matrix<Eigen::Index, Eigen::Dynamic, 1>;

  /** \brief Points per block: the unit of parallel work and of gradient reduction. */
  static constexpr Eigen::Index kBlockSize = 128;

  /** \brief The default architecture, parameters zero, identity standardisation. */
  WeightNetwork() : WeightNetwork(NetworkArchitecture()) {}

  /** \brief A network of the given architecture (validated; throws
   * std::invalid_argument), parameters zero, identity standardisation. */
  explicit WeightNetwork(const NetworkArchitecture& architecture);

  /** \brief The layer sizes. */
  const NetworkArchitecture& getArchitecture() const
  {
    return architecture_;
  }

  /** \brief He-normal weights for the LeakyReLU layers, Xavier-normal scaled by 0.01
   * for the output layer, zero hidden biases, and the output bias logit(0.9) so that
   * every weight starts near 0.9 (training starts from plain GICP).
   * The normals come from std::mt19937 through Box-Muller, so a seed gives the same
   * network on every platform.
   * \param[in] seed the generator seed
   */
  void initialize(std::uint32_t seed);

  /** \brief The flat parameters (layer by layer: weights column-major, then bias). */
  const Vector& getParameters() const
  {
    return parameters_;
  }

  /** \brief Mutable flat parameters, e.g. for an optimiser step. */
  Vector& parameters()
  {
    return parameters_;
  }

  /** \brief Replace all parameters (size must be getArchitecture().numParameters()). */
  void setParameters(const Vector& parameters);

  /** \brief Layer l's weight matrix as a view into the flat parameters. */
  Eigen::Map<const Matrix> layerWeights(int l) const
  {
    return Eigen::Map<const Matrix>(parameters_.data() + architecture_.weightOffset(l),
                                    architecture_.layerOutputSize(l),
                                    architecture_.layerInputSize(l));
  }

  /** \brief Layer l's bias as a view into the flat parameters. */
  Eigen::Map<const Vector> layerBias(int l) const
  {
    return Eigen::Map<const Vector>(parameters_.data() + architecture_.biasOffset(l),
                                    architecture_.layerOutputSize(l));
  }

  /** \brief Standardisation of the raw features, z = (x - mean) / std.
   * \param[in] mean one value per input feature
   * \param[in] std one strictly positive value per input feature
   */
  void setInputStandardization(const Vector& mean, const Vector& std);

  /** \brief Mean subtracted from each raw feature. */
  const Vector& getInputMean() const
  {
    return input_mean_;
  }

  /** \brief Standard deviation each raw feature is divided by. */
  const Vector& getInputStd() const
  {
    return input_std_;
  }

  /** \brief Threads for forward/backward; 0 = omp_get_max_threads() (default 1).
   * Results do not depend on it. */
  void setNumberOfThreads(int threads)
  {
    threads_ = threads;
  }

  /** \brief The thread setting (0 = automatic). */
  int getNumberOfThreads() const
  {
    return threads_;
  }

  /** \brief Per-point weights in (0, 1). Caches the activations for backward().
   * \param[in] inputs raw features, input_dim x N, all finite (else
   *            std::invalid_argument); N may be 0
   * \param[out] weights N values
   */
  void forward(const Eigen::Ref<const Matrix>& inputs, Vector& weights);

  /** \brief Gradients of a loss L through the last forward().
   * \param[in] dL_dw dL/dw_i for the N points of the last forward()
   * \param[out] dL_dparams dL/dparameters, laid out like getParameters()
   * \param[out] dL_dinputs optional: dL/d(raw inputs), input_dim x N
   */
  void backward(const Eigen::Ref<const Vector>& dL_dw,
                Vector& dL_dparams,
                Matrix* dL_dinputs = nullptr);

  /** \brief The same network in another scalar type (parameters and statistics cast).
   */
  template <typename Other> WeightNetwork<Other> cast() const
  {
    WeightNetwork<Other> out(architecture_);
    out.setParameters(parameters_.template cast<Other>());
    out.setInputStandardization(input_mean_.template cast<Other>(),
                                input_std_.template cast<Other>());
    out.setNumberOfThreads(threads_);
    return out;
  }

  /** \brief Take over the forward-pass buffers of another network of the same
   * architecture when they are larger than this one's (e.g. those of a network about to
   * be destroyed), so that this one does not allocate them again. Parameters stay as
   * they are; neither network keeps a forward pass (backward() needs a new forward()).
   * Nothing happens for another architecture. */
  void adoptBuffers(WeightNetwork& other);

private:
  Eigen::Map<const Matrix> localHeadWeights() const;
  Eigen::Map<const Matrix> globalHeadWeights() const;
  void reserve(Eigen::Index n);
  int resolvedThreads() const;

  NetworkArchitecture architecture_;
  Vector parameters_;
  Vector input_mean_;
  Vector input_std_;
  Vector input_inv_std_;
  int threads_ = 1;

  // Caches of the last forward(), capacity_ columns each, n_ in use.
  Eigen::Index n_ = 0;
  Eigen::Index capacity_ = 0;
  bool has_forward_ = false;
  Matrix standardized_;             ///< D x N
  std::vector<Matrix> activations_; ///< per layer, out_l x N (last: the weights)
  std::vector<Matrix> deltas_;
  std::vector<Matrix> transposed_weights_; ///< per layer, W^T (backward)      ///< per
                                           ///< layer, dL/d(pre-activation), out_l x N
  Vector global_;                          ///< C, the max-pooled feature
  IndexVector argmax_;                     ///< C, the point each channel came from
  Matrix block_max_;                       ///< C x blocks, per-block max-pool
  Vector head_bias_;                       ///< W_global g + b of the head's first layer
  Matrix local_grad_;                      ///< C x N, dL/dh_i through the head
  Matrix block_gradients_;                 ///< P x blocks, one gradient slot per block
  Matrix block_global_grad_;               ///< C x blocks, dL/dg contribution per block
  Vector global_grad_;                     ///< C, dL/dg
};

extern template class WeightNetwork<float>;
extern template class WeightNetwork<double>;

} // namespace core
} // namespace pcl_wgicp
