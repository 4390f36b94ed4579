// Cost of the implicit gradient against one forward linearisation, on a
// 10k-point synthetic pair with soft correspondences (k_d = 5), one thread.
//
//   BM_ForwardLinearize   core::WgicpFactor::linearize at T* (neighbour search,
//                         softmax, M, H, g): the unit of comparison
//   BM_ImplicitVjp        core::ImplicitPoseGradient (build A, factorise) +
//                         vectorJacobianProduct for the weights (no search)
//   BM_Backpropagate      WeightedGeneralizedIterativeClosestPoint::backpropagate:
//                         re-linearise at T* + the above (target: <= 3x forward)
//   BM_ComputeGradients   the full 6 x (N + M + 3N) Jacobians, for reference
//
// Run: bench_gradients --benchmark_repetitions=5
// --benchmark_report_aggregates_only=true
#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/core/implicit_gradient.h>
#include <pcl_wgicp/core/kdtree.h>
#include <pcl_wgicp/core/training_losses.h>
#include <pcl_wgicp/core/wgicp_factor.h>
#include <pcl_wgicp/wgicp.h>

#include <pcl/point_types.h>

#include <benchmark/benchmark.h>

#include <memory>
#include <random>
#include <vector>

namespace
{

using PointT = pcl::PointXYZ;
using Cloud = pcl::PointCloud<PointT>;
using WGICP
    = pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<PointT, PointT, double>;
namespace core = pcl_wgicp::core;

constexpr int kPoints = 10000;
constexpr int kSoft = 5;
constexpr double kTau = 0.5;
constexpr double kMaxDistance = 2.0;

/** A point of a 20 m x 20 m yard: ground, walls, boxes, a ramp (metres). */
Eigen::Vector3d
yardPoint(std::mt19937& rng)
{
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double a = u(rng), b = u(rng), which = u(rng);
  if (which < 0.4)
    return { -10.0 + 20.0 * a, -10.0 + 20.0 * b, 0.02 * std::sin(a * 9.0) };
  if (which < 0.55)
    return { 10.0, -10.0 + 20.0 * a, 4.0 * b };
  if (which < 0.7)
    return { -10.0 + 20.0 * a, 10.0, 4.0 * b };
  if (which < 0.9) {
    const double cx = -6.0 + 4.0 * std::floor(4.0 * a);
    const double f = 4.0 * a - std::floor(4.0 * a);
    return f < 0.5 ? Eigen::Vector3d(cx + 2.0 * f * 2.0, -3.0 + 2.0 * b, 1.5)
                   : Eigen::Vector3d(cx + 2.0 * b, -3.0, 3.0 * (f - 0.5));
  }
  return { -8.0 + 4.0 * a, 4.0 + 3.0 * b, 0.5 + 0.6 * a + 0.3 * b };
}

struct Problem {
  Cloud::Ptr source{ new Cloud }, target{ new Cloud };
  std::vector<float> wa_f, wb_f;
  WGICP reg;
  Eigen::Matrix4d T_gt = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d T_star = Eigen::Matrix4d::Identity();
  Eigen::Matrix4d dL_dT = Eigen::Matrix4d::Zero();
  // The same problem at core level.
  core::KdTree::Points src, tgt;
  core::Matrix3dVector src_cov, tgt_cov;
  std::vector<double> wa, wb;
  std::vector<int> active;
  core::KdTree target_tree;
  core::FactorSettings settings;
  bool ok = false;

  core::FactorInput input() const
  {
    core::FactorInput in;
    in.source_points = &src;
    in.source_covariances = &src_cov;
    in.source_weights = &wa;
    in.active_source = &active;
    in.target_points = &tgt;
    in.target_covariances = &tgt_cov;
    in.target_weights = &wb;
    return in;
  }
};

Problem&
problem()
{
  static std::unique_ptr<Problem> p;
  if (p)
    return *p;
  p = std::make_unique<Problem>();
  std::mt19937 rng(1);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::uniform_real_distribution<float> weight(0.3f, 1.0f);
  p->T_gt = core::leftPerturb(
      (core::Vector6d() << 0.01, -0.01, 0.03, 0.4, -0.2, 0.05).finished(),
      Eigen::Matrix4d::Identity());
  const Eigen::Matrix4d inv = p->T_gt.inverse();
  for (int i = 0; i < kPoints; ++i) {
    const Eigen::Vector3d w
        = yardPoint(rng) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const Eigen::Vector3f a
        = (inv.topLeftCorner<3, 3>() * w + inv.topRightCorner<3, 1>()).cast<float>();
    const Eigen::Vector3f b
        = (yardPoint(rng) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)))
              .cast<float>();
    p->source->push_back(PointT(a.x(), a.y(), a.z()));
    p->target->push_back(PointT(b.x(), b.y(), b.z()));
    p->wa_f.push_back(weight(rng));
    p->wb_f.push_back(weight(rng));
    p->src.push_back(a);
    p->tgt.push_back(b);
    p->active.push_back(i);
  }
  WGICP& reg = p->reg;
  reg.setNumberOfThreads(1);
  reg.setInputSource(p->source);
  reg.setInputTarget(p->target);
  reg.setSourceWeights(p->wa_f);
  reg.setTargetWeights(p->wb_f);
  reg.setSoftCorrespondences(kSoft);
  reg.setSoftCorrespondenceScale(kTau);
  reg.setMaxCorrespondenceDistance(kMaxDistance);
  reg.setTransformationEpsilon(1e-12);
  reg.setRotationEpsilon(1e-12);
  Cloud out;
  reg.align(out);
  p->T_star = reg.getFinalTransformation();
  p->dL_dT = core::frobeniusPoseLoss(p->T_star, p->T_gt).gradient;

  p->wa.assign(p->wa_f.begin(), p->wa_f.end());
  p->wb.assign(p->wb_f.begin(), p->wb_f.end());
  core::KdTree source_tree;
  source_tree.build(p->src);
  p->target_tree.build(p->tgt);
  core::computeCovariances(source_tree, p->src, 20, 1e-3, 1, p->src_cov);
  core::computeCovariances(p->target_tree, p->tgt, 20, 1e-3, 1, p->tgt_cov);
  p->settings.num_neighbours = kSoft;
  p->settings.tau = kTau;
  p->settings.max_sq_distance = kMaxDistance * kMaxDistance;
  p->settings.threads = 1;
  p->ok = reg.hasConverged() && reg.backpropagate(p->dL_dT).valid;
  return *p;
}

void
BM_ForwardLinearize(benchmark::State& state)
{
  Problem& p = problem();
  if (!p.ok) {
    state.SkipWithError(
        "the alignment did not converge to a differentiable fixed point");
    return;
  }
  core::WgicpFactor factor(p.input(), core::kdTreeSearch(p.target_tree), p.settings);
  for (auto _ : state) {
    core::LinearSystem sys = factor.linearize(p.T_star);
    benchmark::DoNotOptimize(sys);
  }
  state.counters["pairs"] = factor.linearize(p.T_star).num_pairs;
}
BENCHMARK(BM_ForwardLinearize)->Unit(benchmark::kMillisecond);

void
BM_ImplicitVjp(benchmark::State& state)
{
  Problem& p = problem();
  if (!p.ok) {
    state.SkipWithError(
        "the alignment did not converge to a differentiable fixed point");
    return;
  }
  core::WgicpFactor factor(p.input(), core::kdTreeSearch(p.target_tree), p.settings);
  factor.linearize(p.T_star);
  const core::Vector6d dL_dxi = core::leftPerturbationGradient(p.dL_dT, p.T_star);
  for (auto _ : state) {
    const core::ImplicitPoseGradient g(p.input(), factor.pairs(), p.settings, p.T_star);
    core::ImplicitPoseGradient::Gradients v = g.vectorJacobianProduct(dL_dxi, false);
    benchmark::DoNotOptimize(v);
  }
}
BENCHMARK(BM_ImplicitVjp)->Unit(benchmark::kMillisecond);

void
BM_Backpropagate(benchmark::State& state)
{
  Problem& p = problem();
  if (!p.ok) {
    state.SkipWithError(
        "the alignment did not converge to a differentiable fixed point");
    return;
  }
  for (auto _ : state) {
    WGICP::WeightGradients g = p.reg.backpropagate(p.dL_dT);
    benchmark::DoNotOptimize(g);
  }
}
BENCHMARK(BM_Backpropagate)->Unit(benchmark::kMillisecond);

void
BM_ComputeGradients(benchmark::State& state)
{
  Problem& p = problem();
  if (!p.ok) {
    state.SkipWithError(
        "the alignment did not converge to a differentiable fixed point");
    return;
  }
  for (auto _ : state)
    benchmark::DoNotOptimize(p.reg.computeGradients());
}
BENCHMARK(BM_ComputeGradients)->Unit(benchmark::kMillisecond);

} // namespace

BENCHMARK_MAIN();
