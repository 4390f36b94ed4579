/**
 * The per-point weight network: a compact PointNet (DESIGN.md section 5).
 *
 *   raw features x_i (D)  --standardise-->  z_i = (x_i - mean) / std
 *   shared point MLP      h_i = LReLU(W_P ... LReLU(W_1 z_i + b_1) ... + b_P)   (C)
 *   max-pool              g   = max_i h_i                                       (C)
 *   head on [h_i | g]     w_i = sigmoid(W_L ... LReLU(W_Q [h_i; g] + b_Q) ... + b_L)
 *
 * Everything is stored points-in-columns (a D x N input, one column per point), so
 * each layer is one GEMM over a block of columns. Points are processed in fixed
 * blocks of kBlockSize columns; OpenMP distributes the blocks over threads. Every
 * block writes its own slot of the parameter gradient and the slots are summed in
 * block order, so the results are bit-identical for any number of threads.
 *
 * All buffers live in the network and grow only when a larger cloud arrives: in
 * steady state forward() and backward() allocate nothing (the GEMMs' packing
 * buffers for these sizes are on the stack).
 *
 * Scalar = float is the inference type; Scalar = double is for gradient checks
 * and, if wanted, training.
 */
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

/** \brief Layer sizes of the weight network; DESIGN.md's default is
 * 10 -> 32 -> 64 (point MLP), max-pool, [64 | 64] -> 64 -> 32 -> 1 (head).
 *
 * Layers are numbered 0 .. numLayers()-1: the point layers first, then the head.
 * Layer l has a weight matrix of layerOutputSize(l) x layerInputSize(l) and a bias.
 */
struct NetworkArchitecture {
  /** \brief Number of input features per point (default 10). */
  int input_dim = 10;
  /** \brief Output sizes of the shared point layers (default {32, 64}). */
  std::vector<int> point_layers{ 32, 64 };
  /** \brief Output sizes of the head layers; the last must be 1 (default {64, 32, 1}).
   */
  std::vector<int> head_layers{ 64, 32, 1 };
  /** \brief Negative-side slope of every hidden LeakyReLU, in [0, 1) (default 0.01). */
  double leaky_slope = 0.01;

  /** \brief Total number of layers (point layers + head layers). */
  int numLayers() const
  {
    return static_cast<int>(point_layers.size() + head_layers.size());
  }

  /** \brief Number of point layers. */
  int numPointLayers() const
  {
    return static_cast<int>(point_layers.size());
  }

  /** \brief Size of the per-point (and of the global) feature that is max-pooled. */
  int globalFeatureSize() const
  {
    return point_layers.empty() ? 0 : point_layers.back();
  }

  /** \brief Input size of layer l (the head's first layer sees [local | global]). */
  int layerInputSize(int l) const;

  /** \brief Output size of layer l. */
  int layerOutputSize(int l) const;

  /** \brief Offset of layer l's weight matrix (column-major) in the flat parameters. */
  Eigen::Index weightOffset(int l) const;

  /** \brief Offset of layer l's bias in the flat parameters (right after its weights).
   */
  Eigen::Index biasOffset(int l) const
  {
    return weightOffset(l)
           + static_cast<Eigen::Index>(layerOutputSize(l)) * layerInputSize(l);
  }

  /** \brief Length of the flat parameter vector. */
  Eigen::Index numParameters() const
  {
    return weightOffset(numLayers());
  }

  /** \brief Empty if the architecture is usable, else what is wrong with it. */
  std::string validationError() const;

  /** \brief Throw std::invalid_argument with validationError() unless it is empty. */
  void validate() const;

  /** \brief Equal layer sizes and slope. */
  bool operator==(const NetworkArchitecture& other) const
  {
    return input_dim == other.input_dim && point_layers == other.point_layers
           && head_layers == other.head_layers && leaky_slope == other.leaky_slope;
  }

  /** \brief Not operator==. */
  bool operator!=(const NetworkArchitecture& other) const
  {
    return !(*this == other);
  }
};

/** \brief The network's building blocks, each with its backward pass (points in
 * columns). They are what WeightNetwork composes and what the tests check one by one.
 */
namespace nn
{

/** \brief Y = W X + b (one column per point). */
template <typename Scalar>
inline void
linearForward(const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& W,
              const Eigen::Ref<const Eigen::Matrix<Scalar, -1, 1>>& b,
              const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& X,
              Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> Y)
{
  Y.noalias() = W * X;
  Y.colwise() += b;
}

/** \brief Parameter gradients of linearForward: dW = dY X^T, db = sum_i dY_i. */
template <typename Scalar>
inline void
linearBackwardParameters(const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& X,
                         const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& dY,
                         Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> dW,
                         Eigen::Ref<Eigen::Matrix<Scalar, -1, 1>> db)
{
  dW.noalias() = dY * X.transpose();
  db.noalias() = dY.rowwise().sum();
}

/** \brief Input gradient of linearForward: dX = W^T dY. */
template <typename Scalar>
inline void
linearBackwardInput(const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& W,
                    const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& dY,
                    Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> dX)
{
  dX.noalias() = W.transpose() * dY;
}

/** \brief In-place LeakyReLU: max(a, slope a), slope in [0, 1). */
template <typename Scalar>
inline void
leakyRelu(Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> A, Scalar slope)
{
  A = A.cwiseMax(slope * A);
}

/** \brief In place, dA <- dA * LReLU'(.), from the layer's OUTPUT A (same sign as
 * its input for slope > 0; at exactly 0 the slope is used). */
template <typename Scalar>
inline void
leakyReluBackward(const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& A,
                  Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> dA,
                  Scalar slope)
{
  // A plain loop per column: the compiler vectorises it (Eigen's select is scalar).
  const Eigen::Index rows = A.rows();
  for (Eigen::Index j = 0; j < A.cols(); ++j) {
    const Scalar* a = A.data() + j * A.outerStride();
    Scalar* d = dA.data() + j * dA.outerStride();
    for (Eigen::Index i = 0; i < rows; ++i)
      d[i] *= a[i] > Scalar(0) ? Scalar(1) : slope; // a blend, no branch
  }
}

/** \brief In-place logistic sigmoid 1 / (1 + exp(-a)). */
template <typename Scalar>
inline void
sigmoid(Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> A)
{
  A = (Scalar(1) + (-A.array()).exp()).inverse().matrix();
}

/** \brief In place, dY <- dY * Y (1 - Y) from the sigmoid's output Y. */
template <typename Scalar>
inline void
sigmoidBackward(const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& Y,
                Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> dY)
{
  dY.array() *= Y.array() * (Scalar(1) - Y.array());
}

/** \brief Max over columns of every row; ties go to the lowest column.
 * \param[in] A a C x N matrix, N >= 1
 * \param[out] max C values
 * \param[out] argmax C column indices
 */
template <typename Scalar>
inline void
maxPool(const Eigen::Ref<const Eigen::Matrix<Scalar, -1, -1>>& A,
        Eigen::Ref<Eigen::Matrix<Scalar, -1, 1>> max,
        Eigen::Ref<Eigen::Matrix<Eigen::Index, -1, 1>> argmax)
{
  max = A.col(0);
  argmax.setZero();
  for (Eigen::Index j = 1; j < A.cols(); ++j)
    for (Eigen::Index c = 0; c < A.rows(); ++c)
      if (A(c, j) > max(c)) {
        max(c) = A(c, j);
        argmax(c) = j;
      }
}

/** \brief Backward of maxPool: dA(c, argmax(c)) += dmax(c) (dA must be sized C x N). */
template <typename Scalar>
inline void
maxPoolBackward(const Eigen::Ref<const Eigen::Matrix<Eigen::Index, -1, 1>>& argmax,
                const Eigen::Ref<const Eigen::Matrix<Scalar, -1, 1>>& dmax,
                Eigen::Ref<Eigen::Matrix<Scalar, -1, -1>> dA)
{
  for (Eigen::Index c = 0; c < argmax.size(); ++c)
    dA(c, argmax(c)) += dmax(c);
}

} // namespace nn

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

  /** \brief OpenMP threads for forward/backward; 0 = omp_get_max_threads() (default 1).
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

/** \brief Adam optimiser settings (Kingma and Ba's defaults). */
struct AdamOptions {
  double learning_rate = 1e-3; ///< step size alpha
  double beta1 = 0.9;          ///< decay of the first moment
  double beta2 = 0.999;        ///< decay of the second moment
  double epsilon = 1e-8;       ///< added to sqrt(v_hat)
};

/** \brief Adam with bias correction:
 * m <- b1 m + (1-b1) g, v <- b2 v + (1-b2) g^2, t <- t+1,
 * theta <- theta - lr (m / (1 - b1^t)) / (sqrt(v / (1 - b2^t)) + eps).
 */
template <typename Scalar> class AdamOptimizer
{
public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  /** \brief An optimiser for num_parameters parameters, moments zero, t = 0. */
  explicit AdamOptimizer(Eigen::Index num_parameters, const AdamOptions& options = {})
      : options_(options), m_(Vector::Zero(num_parameters)),
        v_(Vector::Zero(num_parameters))
  {
  }

  /** \brief One update of parameters from gradient (both of num_parameters; the
   * gradient must be finite, else std::invalid_argument and nothing changes). */
  void step(Eigen::Ref<Vector> parameters, const Eigen::Ref<const Vector>& gradient);

  /** \brief Zero the moments and the step count. */
  void reset()
  {
    m_.setZero();
    v_.setZero();
    t_ = 0;
  }

  /** \brief Restore a saved state (e.g. from a training checkpoint). */
  void setState(const Vector& m, const Vector& v, std::int64_t t);

  /** \brief The settings. */
  const AdamOptions& getOptions() const
  {
    return options_;
  }

  /** \brief Change the settings (e.g. a learning-rate schedule); the state is kept. */
  void setOptions(const AdamOptions& options)
  {
    options_ = options;
  }

  /** \brief First moment m. */
  const Vector& getFirstMoment() const
  {
    return m_;
  }

  /** \brief Second moment v. */
  const Vector& getSecondMoment() const
  {
    return v_;
  }

  /** \brief Number of steps taken, t. */
  std::int64_t getStepCount() const
  {
    return t_;
  }

private:
  AdamOptions options_;
  Vector m_;
  Vector v_;
  std::int64_t t_ = 0;
};

extern template class WeightNetwork<float>;
extern template class WeightNetwork<double>;
extern template class AdamOptimizer<float>;
extern template class AdamOptimizer<double>;

} // namespace core
} // namespace pcl_wgicp
