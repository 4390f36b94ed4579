#include <pcl_wgicp/core/adam.h>

#include <cmath>
#include <stdexcept>

namespace pcl_wgicp
{
namespace core
{

template <typename Scalar>
void
AdamOptimizer<Scalar>::step(Eigen::Ref<Vector> parameters,
                            const Eigen::Ref<const Vector>& gradient)
{
  if (parameters.size() != m_.size() || gradient.size() != m_.size())
    throw std::invalid_argument(
        "pcl_wgicp::core::AdamOptimizer::step: expected " + std::to_string(m_.size())
        + " parameters and gradients, got " + std::to_string(parameters.size())
        + " and " + std::to_string(gradient.size()));
  if (!gradient.allFinite())
    throw std::invalid_argument(
        "pcl_wgicp::core::AdamOptimizer::step: non-finite gradient (state unchanged)");
  ++t_;
  const Scalar b1 = static_cast<Scalar>(options_.beta1);
  const Scalar b2 = static_cast<Scalar>(options_.beta2);
  m_ = b1 * m_ + (Scalar(1) - b1) * gradient;
  v_ = b2 * v_ + (Scalar(1) - b2) * gradient.cwiseAbs2();
  const double t = static_cast<double>(t_);
  const Scalar c1 = static_cast<Scalar>(1.0 - std::pow(options_.beta1, t));
  const Scalar c2 = static_cast<Scalar>(1.0 - std::pow(options_.beta2, t));
  const Scalar lr = static_cast<Scalar>(options_.learning_rate);
  const Scalar eps = static_cast<Scalar>(options_.epsilon);
  parameters.array() -= lr * (m_.array() / c1) / ((v_.array() / c2).sqrt() + eps);
}

template <typename Scalar>
void
AdamOptimizer<Scalar>::setState(const Vector& m, const Vector& v, std::int64_t t)
{
  if (m.size() != m_.size() || v.size() != v_.size() || t < 0)
    throw std::invalid_argument(
        "pcl_wgicp::core::AdamOptimizer::setState: moments of the wrong size or t < 0");
  m_ = m;
  v_ = v;
  t_ = t;
}

template class AdamOptimizer<float>;
template class AdamOptimizer<double>;

} // namespace core
} // namespace pcl_wgicp
