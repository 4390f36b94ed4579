/**
 * Adam, the optimiser the weight network is trained with.
 */
#pragma once

#include <Eigen/Core>

#include <cstdint>

namespace pcl_wgicp
{
namespace core
{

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

extern template class AdamOptimizer<float>;
extern template class AdamOptimizer<double>;

} // namespace core
} // namespace pcl_wgicp
