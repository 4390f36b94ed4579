/**
 * The weight network's building blocks (linear layer, LeakyReLU, sigmoid, max-pool),
 * each with its backward pass, points in columns. WeightNetwork composes them (with
 * faster fused kernels for the products); the tests check them one by one.
 */
#pragma once

#include <Eigen/Core>

namespace pcl_wgicp
{
namespace core
{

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
  eigen_assert(max.size() == A.rows() && argmax.size() == A.rows());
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

} // namespace core
} // namespace pcl_wgicp
