// Weight network forward and backward on a 10k-point cloud (float, the default
// 10 -> 32 -> 64 | 128 -> 64 -> 32 -> 1 architecture).
// Targets: forward <= 2 ms on 2 threads; backward <= 3x forward.
#include <pcl_wgicp/core/weight_network.h>

#include <benchmark/benchmark.h>

#include <random>

namespace
{

using pcl_wgicp::core::WeightNetwork;

constexpr int kPoints = 10000;

Eigen::MatrixXf
standardisedInputs(int n)
{
  std::mt19937 rng(1);
  std::normal_distribution<float> normal;
  Eigen::MatrixXf x(10, n);
  for (Eigen::Index i = 0; i < x.size(); ++i)
    x.data()[i] = normal(rng);
  return x;
}

void
BM_WeightNetworkForward(benchmark::State& state)
{
  WeightNetwork<float> net;
  net.initialize(7);
  net.setNumberOfThreads(static_cast<int>(state.range(0)));
  const Eigen::MatrixXf x = standardisedInputs(kPoints);
  Eigen::VectorXf w;
  net.forward(x, w); // warm-up: buffers allocated once
  for (auto _ : state) {
    net.forward(x, w);
    benchmark::DoNotOptimize(w.data());
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}
BENCHMARK(BM_WeightNetworkForward)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

void
BM_WeightNetworkBackward(benchmark::State& state)
{
  WeightNetwork<float> net;
  net.initialize(7);
  net.setNumberOfThreads(static_cast<int>(state.range(0)));
  const Eigen::MatrixXf x = standardisedInputs(kPoints);
  Eigen::VectorXf w, grad;
  Eigen::MatrixXf dx;
  net.forward(x, w);
  const Eigen::VectorXf dL_dw = Eigen::VectorXf::Constant(kPoints, 1e-3f);
  const bool with_inputs = state.range(1) != 0;
  net.backward(dL_dw, grad, with_inputs ? &dx : nullptr); // warm-up
  for (auto _ : state) {
    net.backward(dL_dw, grad, with_inputs ? &dx : nullptr);
    benchmark::DoNotOptimize(grad.data());
  }
  state.SetItemsProcessed(state.iterations() * kPoints);
}
BENCHMARK(BM_WeightNetworkBackward)
    ->ArgNames({ "threads", "input_grad" })
    ->Args({ 1, 0 })
    ->Args({ 2, 0 })
    ->Args({ 2, 1 })
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

} // namespace

BENCHMARK_MAIN();
