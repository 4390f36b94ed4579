// Bodies of core/implicit_gradient.h: the fixed-point system, its refinement
// and ImplicitPoseGradient, compiled once.
#include <pcl_wgicp/core/implicit_gradient.h>

#include <pcl_wgicp/common/parallel.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace pcl_wgicp
{
namespace core
{
namespace detail
{

void
evaluateSource(const FactorInput& in,
               const std::vector<FactorPair>& pairs,
               const FactorSettings& settings,
               int kd,
               int s,
               const Eigen::Matrix3d& R,
               const Eigen::Vector3d& t,
               SourceEval& src,
               PairEval* out)
{
  const int i = (*in.active_source)[s];
  src.source = i;
  src.wa = (*in.source_weights)[i];
  src.p = R * (*in.source_points)[i].cast<double>() + t;
  src.S = R * (*in.source_covariances)[i] * R.transpose();
  src.J.leftCols<3>() = skew(src.p);
  src.J.rightCols<3>() = -Eigen::Matrix3d::Identity();
  src.beta.setZero();
  src.count = 0;
  const std::size_t base = static_cast<std::size_t>(s) * kd;
  for (int m = 0; m < kd; ++m) {
    const FactorPair& pr = pairs[base + m];
    if (pr.target < 0)
      continue;
    PairEval& e = out[src.count++];
    e.target = pr.target;
    e.slot = static_cast<int>(base + m);
    e.d = (*in.target_points)[pr.target].cast<double>() - src.p;
    e.rho = std::sqrt(e.d.squaredNorm() + settings.delta * settings.delta);
  }
  if (src.count == 0)
    return;

  if (kd == 1) {
    PairEval& e = out[0];
    e.omega = (*in.target_weights)[e.target];
    e.softmax_scale = 0.0;
    e.weight_scale = 0.0;
  } else {
    double max_logit = -std::numeric_limits<double>::infinity();
    for (int m = 0; m < src.count; ++m) {
      PairEval& e = out[m];
      const double wb_raw = (*in.target_weights)[e.target];
      const bool clamped = !(wb_raw > kSoftmaxMinTargetWeight);
      const double wb = clamped ? kSoftmaxMinTargetWeight : wb_raw;
      e.omega = -e.rho / (settings.tau * wb); // the logit, for now
      e.softmax_scale = 1.0 / (settings.tau * wb * e.rho);
      e.weight_scale = clamped ? 0.0 : e.rho / (settings.tau * wb * wb);
      max_logit = std::max(max_logit, e.omega);
    }
    double sum = 0.0;
    for (int m = 0; m < src.count; ++m) {
      out[m].omega = std::exp(out[m].omega - max_logit);
      sum += out[m].omega;
    }
    for (int m = 0; m < src.count; ++m)
      out[m].omega /= sum;
  }

  for (int m = 0; m < src.count; ++m) {
    PairEval& e = out[m];
    e.M = ((*in.target_covariances)[e.target] + src.S).inverse();
    e.u = e.M * e.d;
    e.gamma.noalias() = src.J.transpose() * e.u;
    src.beta += e.omega * e.gamma;
  }
}

} // namespace detail

FixedPointSystem
linearizeFixedPoint(const FactorInput& input,
                    const std::vector<FactorPair>& pairs,
                    const FactorSettings& settings,
                    const Eigen::Matrix4d& T,
                    bool exact)
{
  const int kd = std::max(1, settings.num_neighbours);
  if (!detail::pairsMatch(input, pairs, kd)) {
    FixedPointSystem bad;
    bad.A.setConstant(std::numeric_limits<double>::quiet_NaN());
    return bad;
  }
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T.topRightCorner<3, 1>();
  const int n = static_cast<int>(input.active_source->size());
  auto block = [&](int begin, int end, FixedPointSystem& acc) {
    std::vector<detail::PairEval> ev(kd);
    detail::SourceEval src;
    for (int s = begin; s < end; ++s) {
      detail::evaluateSource(input, pairs, settings, kd, s, R, t, src, ev.data());
      for (int m = 0; m < src.count; ++m) {
        const detail::PairEval& e = ev[m];
        const double w = src.wa * e.omega;
        if (w == 0.0)
          continue;
        ++acc.num_pairs;
        const Eigen::Matrix<double, 3, 6> MJ = e.M * src.J;
        const Matrix6d JMJ = src.J.transpose() * MJ;
        acc.H.noalias() += w * JMJ;
        acc.g.noalias() += w * e.gamma;
        if (!exact)
          continue;
        acc.A.noalias() += w * JMJ;
        // J depends on p: d(J^T) u = [[dp]x^T u; 0] = -[u]x J dxi on the rotation rows.
        acc.A.topRows<3>().noalias() -= w * skew(e.u) * src.J;
        // M depends on R: dM d = M ([S u]x - S [u]x) domega.
        const Eigen::Matrix3d dMd = e.M * (skew(src.S * e.u) - src.S * skew(e.u));
        acc.A.leftCols<3>().noalias() += w * src.J.transpose() * dMd;
        // The softmax depends on d: d omega_ij = omega_ij (dl_ij - sum_m omega_im
        // dl_im) with dl_ij = -d_ij^T J dxi / (tau w^B_j rho_ij); summed over j this is
        // sum_j omega_ij dl_ij (gamma_ij - beta_i).
        if (kd > 1) {
          const Eigen::Matrix<double, 1, 6> dJ = e.d.transpose() * src.J;
          acc.A.noalias() -= (w * e.softmax_scale) * (e.gamma - src.beta) * dJ;
        }
      }
    }
  };
  FixedPointSystem sys
      = deterministicReduce(n, settings.threads, FixedPointSystem(), block);
  if (!exact)
    sys.A = sys.H;
  return sys;
}

bool
refineFixedPoint(const FactorInput& input,
                 const std::vector<FactorPair>& pairs,
                 const FactorSettings& settings,
                 Eigen::Matrix4d& T,
                 double step_tolerance,
                 int max_iterations,
                 double* last_step)
{
  double norm = std::numeric_limits<double>::infinity();
  for (int it = 0; it < max_iterations; ++it) {
    const FixedPointSystem sys = linearizeFixedPoint(input, pairs, settings, T);
    if (!sys.A.allFinite() || !sys.g.allFinite())
      break;
    const Vector6d step = sys.A.fullPivLu().solve(-sys.g);
    if (!step.allFinite())
      break;
    norm = step.norm();
    T = leftPerturb(step, T);
    if (norm < step_tolerance) {
      if (last_step)
        *last_step = norm;
      return true;
    }
  }
  if (last_step)
    *last_step = norm;
  return false;
}

const char*
toString(GradientStatus status)
{
  switch (status) {
  case GradientStatus::ok:
    return "ok";
  case GradientStatus::invalid_input:
    return "invalid input (pairs do not match the clouds, or the pose is not a finite "
           "rigid "
           "transform)";
  case GradientStatus::ill_conditioned:
    return "ill-conditioned fixed-point Jacobian A (the pose is not observable in some "
           "direction)";
  case GradientStatus::not_converged:
    return "not converged (the Gauss-Newton step at the final pose is too large)";
  }
  return "unknown";
}

ImplicitPoseGradient::ImplicitPoseGradient(
    const FactorInput& input,
    const std::vector<FactorPair>& pairs,
    const FactorSettings& settings,
    const Eigen::Matrix4d& T,
    const ImplicitGradientSettings& gradient_settings)
    : in_(input), pairs_(pairs), settings_(settings), T_(T)
{
  kd_ = std::max(1, settings_.num_neighbours);
  const Eigen::Matrix3d R = T_.topLeftCorner<3, 3>();
  const bool rigid
      = T_.allFinite()
        && (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff()
               < 1e-6
        && R.determinant() > 0.0;
  if (!detail::pairsMatch(in_, pairs_, kd_) || !rigid || !in_.source_points
      || !in_.target_points)
    return; // status_ stays invalid_input
  sys_ = linearizeFixedPoint(in_, pairs_, settings_, T_, gradient_settings.exact);
  status_ = GradientStatus::ill_conditioned;
  if (!sys_.A.allFinite() || !sys_.H.allFinite() || !sys_.g.allFinite())
    return;
  // Jacobi scaling D A D makes the condition number unit-free.
  Vector6d scale;
  for (int k = 0; k < 6; ++k) {
    const double a = std::abs(sys_.A(k, k));
    scale[k] = a > 0.0 ? 1.0 / std::sqrt(a) : 0.0;
  }
  const Matrix6d scaled = scale.asDiagonal() * sys_.A * scale.asDiagonal();
  const Vector6d sv = Eigen::JacobiSVD<Matrix6d>(scaled).singularValues();
  rcond_ = sv[0] > 0.0 && std::isfinite(sv[0]) ? sv[5] / sv[0] : 0.0;
  if (!(rcond_ >= gradient_settings.min_reciprocal_condition))
    return;
  lu_.compute(sys_.A);
  step_ = sys_.H.fullPivLu().solve(-sys_.g).norm();
  if (!(step_ <= gradient_settings.max_fixed_point_step)) {
    status_ = GradientStatus::not_converged;
    return;
  }
  status_ = GradientStatus::ok;
}

void
ImplicitPoseGradient::partialSourceWeights(Eigen::MatrixXd& out) const
{
  out.setZero(6, sourceSize());
  forEachSource([&](const detail::SourceEval& src, const detail::PairEval*) {
    out.col(src.source) = src.beta;
  });
}

void
ImplicitPoseGradient::partialTargetWeights(Eigen::MatrixXd& out) const
{
  std::vector<Vector6d, Eigen::aligned_allocator<Vector6d>> per_pair(pairs_.size(),
                                                                     Vector6d::Zero());
  forEachSource([&](const detail::SourceEval& src, const detail::PairEval* ev) {
    for (int m = 0; m < src.count; ++m)
      per_pair[ev[m].slot] = targetWeightTerm(src, ev[m]);
  });
  out.setZero(6, targetSize());
  for (std::size_t k = 0; k < pairs_.size(); ++k) // serial scatter: deterministic
    if (pairs_[k].target >= 0)
      out.col(pairs_[k].target) += per_pair[k];
}

void
ImplicitPoseGradient::partialSourcePoints(Eigen::MatrixXd& out) const
{
  out.setZero(6, 3 * sourceSize());
  forEachSource([&](const detail::SourceEval& src, const detail::PairEval* ev) {
    out.middleCols<3>(3 * static_cast<Eigen::Index>(src.source)) = pointTerm(src, ev);
  });
}

Eigen::MatrixXd
ImplicitPoseGradient::partialSourceWeights() const
{
  Eigen::MatrixXd out;
  partialSourceWeights(out);
  return out;
}

Eigen::MatrixXd
ImplicitPoseGradient::partialTargetWeights() const
{
  Eigen::MatrixXd out;
  partialTargetWeights(out);
  return out;
}

Eigen::MatrixXd
ImplicitPoseGradient::partialSourcePoints() const
{
  Eigen::MatrixXd out;
  partialSourcePoints(out);
  return out;
}

void
ImplicitPoseGradient::toPoseJacobian(Eigen::MatrixXd& partial) const
{
  if (!valid()) {
    partial.setZero();
    return;
  }
  // Column by column with the 6 x 6 inverse, in place: a solve of the whole 6 x n
  // matrix allocates two 6 x n temporaries and a packing buffer per call, which the
  // allocator may hand back to the system and fault in again on the next call; a
  // fixed-size solve per column costs ten times the product.
  const Matrix6d minus_inverse = -lu_.inverse();
  for (Eigen::Index j = 0; j < partial.cols(); ++j) {
    const Vector6d column = partial.col(j);
    partial.col(j).noalias() = minus_inverse * column;
  }
}

void
ImplicitPoseGradient::poseJacobianSourceWeights(Eigen::MatrixXd& out) const
{
  partialSourceWeights(out);
  toPoseJacobian(out);
}

void
ImplicitPoseGradient::poseJacobianTargetWeights(Eigen::MatrixXd& out) const
{
  partialTargetWeights(out);
  toPoseJacobian(out);
}

void
ImplicitPoseGradient::poseJacobianSourcePoints(Eigen::MatrixXd& out) const
{
  partialSourcePoints(out);
  toPoseJacobian(out);
}

Eigen::MatrixXd
ImplicitPoseGradient::poseJacobianSourceWeights() const
{
  Eigen::MatrixXd out;
  poseJacobianSourceWeights(out);
  return out;
}

Eigen::MatrixXd
ImplicitPoseGradient::poseJacobianTargetWeights() const
{
  Eigen::MatrixXd out;
  poseJacobianTargetWeights(out);
  return out;
}

Eigen::MatrixXd
ImplicitPoseGradient::poseJacobianSourcePoints() const
{
  Eigen::MatrixXd out;
  poseJacobianSourcePoints(out);
  return out;
}

ImplicitPoseGradient::Gradients
ImplicitPoseGradient::vectorJacobianProduct(const Vector6d& dL_dxi,
                                            bool with_points) const
{
  Gradients out;
  out.source_weights = Eigen::VectorXd::Zero(sourceSize());
  out.target_weights = Eigen::VectorXd::Zero(targetSize());
  if (with_points)
    out.source_points = Eigen::VectorXd::Zero(3 * sourceSize());
  if (!valid())
    return out;
  const Vector6d lambda = adjoint(dL_dxi);
  std::vector<double> per_pair(pairs_.size(), 0.0);
  forEachSource([&](const detail::SourceEval& src, const detail::PairEval* ev) {
    out.source_weights[src.source] = -lambda.dot(src.beta);
    for (int m = 0; m < src.count; ++m)
      per_pair[ev[m].slot] = -lambda.dot(targetWeightTerm(src, ev[m]));
    if (with_points)
      out.source_points.segment<3>(3 * static_cast<Eigen::Index>(src.source))
          = -(lambda.transpose() * pointTerm(src, ev)).transpose();
  });
  for (std::size_t k = 0; k < pairs_.size(); ++k) // serial scatter: deterministic
    if (pairs_[k].target >= 0)
      out.target_weights[pairs_[k].target] += per_pair[k];
  return out;
}

template <typename F>
void
ImplicitPoseGradient::forEachSource(F&& f) const
{
  if (!detail::pairsMatch(in_, pairs_, kd_))
    return;
  const Eigen::Matrix3d R = T_.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T_.topRightCorner<3, 1>();
  const int n = static_cast<int>(in_.active_source->size());
  const int block = 256;
  const int num_blocks = (n + block - 1) / block;
  common::parallelFor(num_blocks, settings_.threads, [&](int b) {
    std::vector<detail::PairEval> ev(kd_);
    detail::SourceEval src;
    for (int s = b * block; s < std::min(n, (b + 1) * block); ++s) {
      detail::evaluateSource(in_, pairs_, settings_, kd_, s, R, t, src, ev.data());
      f(static_cast<const detail::SourceEval&>(src),
        static_cast<const detail::PairEval*>(ev.data()));
    }
  });
}

Vector6d
ImplicitPoseGradient::targetWeightTerm(const detail::SourceEval& src,
                                       const detail::PairEval& e) const
{
  if (kd_ == 1)
    return src.wa * e.gamma;
  return (src.wa * e.omega * e.weight_scale) * (e.gamma - src.beta);
}

Eigen::Matrix<double, 6, 3>
ImplicitPoseGradient::pointTerm(const detail::SourceEval& src,
                                const detail::PairEval* ev) const
{
  Eigen::Matrix<double, 6, 3> acc = Eigen::Matrix<double, 6, 3>::Zero();
  const Eigen::Matrix3d P = skew(src.p);
  for (int m = 0; m < src.count; ++m) {
    const detail::PairEval& e = ev[m];
    if (e.omega == 0.0)
      continue;
    Eigen::Matrix<double, 6, 3> G;
    G.topRows<3>() = skew(e.u) + P * e.M;
    G.bottomRows<3>() = e.M;
    if (kd_ > 1)
      G.noalias() += e.softmax_scale * (e.gamma - src.beta) * e.d.transpose();
    acc += e.omega * G;
  }
  return src.wa * acc * T_.topLeftCorner<3, 3>();
}

} // namespace core
} // namespace pcl_wgicp
