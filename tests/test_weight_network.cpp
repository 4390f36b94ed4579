// Weight network: every layer, the whole network and Adam against independent
// references (central finite differences in double precision, closed forms).
#include <pcl_wgicp/core/weight_network.h>

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

// This file's own namespace: the unity build compiles several test files together.
namespace test_weight_network
{

using pcl_wgicp::core::AdamOptimizer;
using pcl_wgicp::core::AdamOptions;
using pcl_wgicp::core::NetworkArchitecture;
using pcl_wgicp::core::WeightNetwork;
namespace nn = pcl_wgicp::core::nn;

namespace
{

using MatrixXd = Eigen::MatrixXd;
using VectorXd = Eigen::VectorXd;

// Analytic gradients must match central differences to this relative error,
// measured as max |analytic - numeric| / max |numeric|.
constexpr double kGradientTolerance = 1e-6;
constexpr double kStep = 1e-6;

MatrixXd
randomMatrix(Eigen::Index rows,
             Eigen::Index cols,
             std::mt19937& rng,
             double scale = 1.0)
{
  std::uniform_real_distribution<double> u(-scale, scale);
  MatrixXd m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i)
    m.data()[i] = u(rng);
  return m;
}

/** Central differences of f with respect to every entry of x (x is restored). */
VectorXd
numericGradient(const std::function<double()>& f, double* x, Eigen::Index n)
{
  VectorXd g(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double saved = x[i];
    x[i] = saved + kStep;
    const double up = f();
    x[i] = saved - kStep;
    const double down = f();
    x[i] = saved;
    g(i) = (up - down) / (2.0 * kStep);
  }
  return g;
}

double
relativeError(const VectorXd& analytic, const VectorXd& numeric)
{
  EXPECT_EQ(analytic.size(), numeric.size());
  const double scale = numeric.cwiseAbs().maxCoeff();
  EXPECT_GT(scale, 0.0) << "degenerate check: the gradient is zero";
  return (analytic - numeric).cwiseAbs().maxCoeff() / scale;
}

/** Random raw features with a non-trivial standardisation. */
struct Problem {
  WeightNetwork<double> net;
  MatrixXd inputs;
  VectorXd dL_dw; // the loss is L = sum_i c_i w_i, so dL/dw = c
};

Problem
makeProblem(const NetworkArchitecture& arch, Eigen::Index n, std::uint32_t seed)
{
  std::mt19937 rng(seed);
  Problem p{ WeightNetwork<double>(arch), MatrixXd(), VectorXd() };
  p.net.initialize(seed);
  // Larger output-layer weights than the initialisation so the head is not flat.
  const int last = arch.numLayers() - 1;
  const Eigen::Index off = arch.weightOffset(last);
  const Eigen::Index count = arch.biasOffset(last) - off;
  p.net.parameters().segment(off, count) *= 100.0;
  p.net.parameters()(arch.biasOffset(last)) = 0.3;
  VectorXd mean = randomMatrix(arch.input_dim, 1, rng);
  VectorXd std = (randomMatrix(arch.input_dim, 1, rng).array().abs() + 0.5).matrix();
  p.net.setInputStandardization(mean, std);
  p.inputs = (randomMatrix(arch.input_dim, n, rng, 1.5).array().colwise() * std.array()
              + (mean.replicate(1, n)).array())
                 .matrix();
  p.dL_dw = randomMatrix(n, 1, rng);
  return p;
}

double
loss(WeightNetwork<double>& net, const MatrixXd& inputs, const VectorXd& c)
{
  VectorXd w;
  net.forward(inputs, w);
  return c.dot(w);
}

} // namespace

// ---------------------------------------------------------------- layers

TEST(WeightNetworkLayers, LinearGradients)
{
  std::mt19937 rng(1);
  MatrixXd W = randomMatrix(4, 3, rng);
  VectorXd b = randomMatrix(4, 1, rng);
  MatrixXd X = randomMatrix(3, 6, rng);
  const MatrixXd C = randomMatrix(4, 6, rng);
  MatrixXd Y(4, 6);
  const auto f = [&] {
    nn::linearForward<double>(W, b, X, Y);
    return (C.array() * Y.array()).sum();
  };
  f();
  EXPECT_NEAR(Y(2, 5), W.row(2).dot(X.col(5)) + b(2), 1e-15);

  MatrixXd dW(4, 3), dX(3, 6);
  VectorXd db(4);
  nn::linearBackwardParameters<double>(X, C, dW, db);
  nn::linearBackwardInput<double>(W, C, dX);
  EXPECT_LE(relativeError(dW.reshaped(), numericGradient(f, W.data(), W.size())),
            kGradientTolerance);
  EXPECT_LE(relativeError(db, numericGradient(f, b.data(), b.size())),
            kGradientTolerance);
  EXPECT_LE(relativeError(dX.reshaped(), numericGradient(f, X.data(), X.size())),
            kGradientTolerance);
}

TEST(WeightNetworkLayers, LeakyReluValuesAndGradient)
{
  MatrixXd a(1, 4);
  a << -2.0, -0.5, 0.25, 3.0;
  nn::leakyRelu<double>(a, 0.1);
  EXPECT_DOUBLE_EQ(a(0), -0.2);
  EXPECT_DOUBLE_EQ(a(1), -0.05);
  EXPECT_DOUBLE_EQ(a(2), 0.25);
  EXPECT_DOUBLE_EQ(a(3), 3.0);

  // Away from the kink at 0.
  std::mt19937 rng(2);
  MatrixXd x = randomMatrix(5, 7, rng);
  x = (x.array() + x.array().sign() * 0.05).matrix();
  const MatrixXd C = randomMatrix(5, 7, rng);
  MatrixXd y;
  const auto f = [&] {
    y = x;
    nn::leakyRelu<double>(y, 0.1);
    return (C.array() * y.array()).sum();
  };
  f();
  MatrixXd dy = C;
  nn::leakyReluBackward<double>(y, dy, 0.1);
  EXPECT_LE(relativeError(dy.reshaped(), numericGradient(f, x.data(), x.size())),
            kGradientTolerance);
}

TEST(WeightNetworkLayers, SigmoidValuesAndGradient)
{
  MatrixXd a(1, 3);
  a << 0.0, std::log(9.0), -std::log(3.0);
  nn::sigmoid<double>(a);
  EXPECT_DOUBLE_EQ(a(0), 0.5);
  EXPECT_NEAR(a(1), 0.9, 1e-15);
  EXPECT_NEAR(a(2), 0.25, 1e-15);

  std::mt19937 rng(3);
  MatrixXd x = randomMatrix(3, 8, rng, 4.0);
  const MatrixXd C = randomMatrix(3, 8, rng);
  MatrixXd y;
  const auto f = [&] {
    y = x;
    nn::sigmoid<double>(y);
    return (C.array() * y.array()).sum();
  };
  f();
  MatrixXd dy = C;
  nn::sigmoidBackward<double>(y, dy);
  EXPECT_LE(relativeError(dy.reshaped(), numericGradient(f, x.data(), x.size())),
            kGradientTolerance);
}

TEST(WeightNetworkLayers, MaxPoolValuesTiesAndGradient)
{
  MatrixXd a(2, 4);
  a << 1.0, 3.0, 3.0, 2.0, //
      -1.0, -4.0, -0.5, -0.5;
  VectorXd max(2);
  Eigen::Matrix<Eigen::Index, -1, 1> arg(2);
  nn::maxPool<double>(a, max, arg);
  EXPECT_EQ(max(0), 3.0);
  EXPECT_EQ(arg(0), 1); // tie: the lowest column
  EXPECT_EQ(max(1), -0.5);
  EXPECT_EQ(arg(1), 2);

  // Away from ties: entries at least 0.01 apart.
  std::mt19937 rng(4);
  MatrixXd x(3, 6);
  std::vector<double> values(x.size());
  for (std::size_t i = 0; i < values.size(); ++i)
    values[i] = 0.01 * static_cast<double>(i);
  std::shuffle(values.begin(), values.end(), rng);
  std::copy(values.begin(), values.end(), x.data());
  const VectorXd c = randomMatrix(3, 1, rng);
  max.resize(3); // one value and index per row of x (found by AddressSanitizer)
  arg.resize(3);
  const auto f = [&] {
    nn::maxPool<double>(x, max, arg);
    return c.dot(max);
  };
  f();
  MatrixXd dx = MatrixXd::Zero(3, 6);
  nn::maxPoolBackward<double>(arg, c, dx);
  EXPECT_LE(relativeError(dx.reshaped(), numericGradient(f, x.data(), x.size())),
            kGradientTolerance);
}

// ---------------------------------------------------------------- network

TEST(WeightNetwork, DefaultArchitectureMatchesDesign)
{
  const NetworkArchitecture arch;
  EXPECT_EQ(arch.numLayers(), 5);
  EXPECT_EQ(arch.layerInputSize(0), 10);
  EXPECT_EQ(arch.layerOutputSize(1), 64);
  EXPECT_EQ(arch.layerInputSize(2), 128);
  EXPECT_EQ(arch.layerOutputSize(4), 1);
  EXPECT_EQ(arch.numParameters(),
            (10 * 32 + 32) + (32 * 64 + 64) + (128 * 64 + 64) + (64 * 32 + 32)
                + (32 + 1));
  EXPECT_TRUE(arch.validationError().empty());

  NetworkArchitecture bad = arch;
  bad.head_layers.back() = 2;
  EXPECT_NE(bad.validationError().find("last head layer"), std::string::npos);
  EXPECT_THROW(WeightNetwork<float>{ bad }, std::invalid_argument);
  bad = arch;
  bad.leaky_slope = 1.5;
  EXPECT_THROW(bad.validate(), std::invalid_argument);
}

TEST(WeightNetwork, ParameterGradientMatchesFiniteDifferences)
{
  // One block: every parameter is checked.
  Problem p = makeProblem(NetworkArchitecture(), 9, 11);
  VectorXd w, grad;
  p.net.forward(p.inputs, w);
  p.net.backward(p.dL_dw, grad);
  const auto f = [&] { return loss(p.net, p.inputs, p.dL_dw); };
  const VectorXd numeric
      = numericGradient(f, p.net.parameters().data(), p.net.parameters().size());
  EXPECT_LE(relativeError(grad, numeric), kGradientTolerance);
}

TEST(WeightNetwork, InputGradientMatchesFiniteDifferences)
{
  // Several blocks (the max-pool argmaxes fall in different blocks).
  Problem p = makeProblem(
      NetworkArchitecture(), 2 * WeightNetwork<double>::kBlockSize + 17, 12);
  VectorXd w, grad;
  MatrixXd dx;
  p.net.forward(p.inputs, w);
  p.net.backward(p.dL_dw, grad, &dx);
  ASSERT_EQ(dx.rows(), p.inputs.rows());
  ASSERT_EQ(dx.cols(), p.inputs.cols());
  const auto f = [&] { return loss(p.net, p.inputs, p.dL_dw); };
  const VectorXd numeric = numericGradient(f, p.inputs.data(), p.inputs.size());
  EXPECT_LE(relativeError(dx.reshaped(), numeric), kGradientTolerance);

  // A sample of parameters over the multi-block reduction, every layer touched.
  std::mt19937 rng(5);
  std::uniform_int_distribution<Eigen::Index> pick(0, p.net.parameters().size() - 1);
  VectorXd analytic(300), sampled(300);
  for (int k = 0; k < 300; ++k) {
    const Eigen::Index i = pick(rng);
    analytic(k) = grad(i);
    sampled(k) = numericGradient(f, p.net.parameters().data() + i, 1)(0);
  }
  EXPECT_LE(relativeError(analytic, sampled), kGradientTolerance);
}

TEST(WeightNetwork, DeeperArchitectureGradient)
{
  NetworkArchitecture arch;
  arch.input_dim = 4;
  arch.point_layers = { 6, 5, 7 };
  arch.head_layers = { 3, 1 };
  arch.leaky_slope = 0.2;
  Problem p = makeProblem(arch, 2 * WeightNetwork<double>::kBlockSize + 3, 13);
  VectorXd w, grad;
  MatrixXd dx;
  p.net.forward(p.inputs, w);
  p.net.backward(p.dL_dw, grad, &dx);
  const auto f = [&] { return loss(p.net, p.inputs, p.dL_dw); };
  EXPECT_LE(relativeError(grad,
                          numericGradient(
                              f, p.net.parameters().data(), p.net.parameters().size())),
            kGradientTolerance);
  EXPECT_LE(relativeError(dx.reshaped(),
                          numericGradient(f, p.inputs.data(), p.inputs.size())),
            kGradientTolerance);
}

TEST(WeightNetwork, InitialWeightsNearPointNine)
{
  WeightNetwork<float> net;
  net.initialize(42);
  std::mt19937 rng(6);
  // Standardised-looking inputs (unit variance) for 20000 points.
  const Eigen::MatrixXf x = randomMatrix(10, 20000, rng, std::sqrt(3.0)).cast<float>();
  Eigen::VectorXf w;
  net.forward(x, w);
  ASSERT_EQ(w.size(), 20000);
  EXPECT_NEAR(w.mean(), 0.9f, 0.01f);
  EXPECT_GT(w.minCoeff(), 0.88f);
  EXPECT_LT(w.maxCoeff(), 0.92f);
  EXPECT_GT(w.maxCoeff() - w.minCoeff(), 1e-5f)
      << "weights should still depend on the point";

  WeightNetwork<float> same, other;
  same.initialize(42);
  other.initialize(43);
  EXPECT_EQ(same.getParameters(), net.getParameters());
  EXPECT_NE(other.getParameters(), net.getParameters());
}

TEST(WeightNetwork, FloatMatchesDouble)
{
  Problem p = makeProblem(NetworkArchitecture(), 10000, 14);
  VectorXd wd;
  p.net.forward(p.inputs, wd);
  // The output layer is affine in its parameters: rescale it so the logits have
  // mean 0 and standard deviation 2 (outputs spread over (0, 1), unsaturated).
  {
    const NetworkArchitecture& arch = p.net.getArchitecture();
    const int last = arch.numLayers() - 1;
    const double b = p.net.getParameters()(arch.biasOffset(last));
    const Eigen::ArrayXd z = (wd.array() / (1.0 - wd.array())).log();
    const double sd = std::sqrt((z - z.mean()).square().mean());
    const double scale = 2.0 / sd;
    const Eigen::Index off = arch.weightOffset(last);
    p.net.parameters().segment(off, arch.biasOffset(last) - off) *= scale;
    p.net.parameters()(arch.biasOffset(last)) = scale * (b - z.mean());
    p.net.forward(p.inputs, wd);
  }
  WeightNetwork<float> nf = p.net.cast<float>();
  Eigen::VectorXf wf;
  nf.forward(p.inputs.cast<float>(), wf);
  ASSERT_EQ(wf.size(), wd.size());
  EXPECT_LE((wf.cast<double>() - wd).cwiseAbs().maxCoeff(), 1e-5);
  EXPECT_GT(wd.maxCoeff() - wd.minCoeff(), 0.1) << "the check needs varied outputs";
  EXPECT_GT(wd.minCoeff(), 1e-4) << "the check needs unsaturated outputs";
  EXPECT_LT(wd.maxCoeff(), 1.0 - 1e-4) << "the check needs unsaturated outputs";
}

TEST(WeightNetwork, FloatBackwardMatchesDouble)
{
  // The float path may run its own kernels: its gradients must agree with double's.
  Problem p = makeProblem(NetworkArchitecture(), 3000, 16);
  VectorXd wd, gd;
  MatrixXd xd;
  p.net.forward(p.inputs, wd);
  p.net.backward(p.dL_dw, gd, &xd);
  WeightNetwork<float> nf = p.net.cast<float>();
  nf.setNumberOfThreads(2);
  Eigen::VectorXf wf, gf;
  Eigen::MatrixXf xf;
  nf.forward(p.inputs.cast<float>(), wf);
  nf.backward(p.dL_dw.cast<float>(), gf, &xf);
  EXPECT_LE(relativeError(gf.cast<double>(), gd), 1e-4);
  EXPECT_LE(relativeError(xf.cast<double>().reshaped(), xd.reshaped()), 1e-4);
}

TEST(WeightNetwork, IdenticalForOneAndTwoThreadsAndAcrossRuns)
{
  Problem p = makeProblem(NetworkArchitecture(), 5000, 15);
  WeightNetwork<float> a = p.net.cast<float>();
  WeightNetwork<float> b = p.net.cast<float>();
  a.setNumberOfThreads(1);
  b.setNumberOfThreads(2);
  const Eigen::MatrixXf x = p.inputs.cast<float>();
  const Eigen::VectorXf c = p.dL_dw.cast<float>();
  Eigen::VectorXf wa, wb, ga, gb;
  Eigen::MatrixXf xa, xb;
  a.forward(x, wa);
  a.backward(c, ga, &xa);
  b.forward(x, wb);
  b.backward(c, gb, &xb);
  EXPECT_EQ(wa, wb);
  EXPECT_EQ(ga, gb);
  EXPECT_EQ(xa, xb);
  for (int run = 0; run < 3; ++run) {
    Eigen::VectorXf w2, g2;
    Eigen::MatrixXf x2;
    b.forward(x, w2);
    b.backward(c, g2, &x2);
    EXPECT_EQ(w2, wa);
    EXPECT_EQ(g2, ga);
    EXPECT_EQ(x2, xa);
  }
  // A smaller cloud after a larger one reuses the buffers and is still right.
  Eigen::VectorXf small, small_ref;
  b.forward(x.leftCols(300), small);
  WeightNetwork<float> fresh = p.net.cast<float>();
  fresh.forward(x.leftCols(300), small_ref);
  EXPECT_EQ(small, small_ref);
}

TEST(WeightNetwork, AdoptedBuffersGiveTheSameResults)
{
  Problem p = makeProblem(NetworkArchitecture(), 3000, 16);
  const Eigen::MatrixXf x = p.inputs.cast<float>();
  const Eigen::VectorXf c = p.dL_dw.cast<float>();
  WeightNetwork<float> reference = p.net.cast<float>();
  Eigen::VectorXf w_ref, g_ref;
  reference.forward(x, w_ref);
  reference.backward(c, g_ref);

  // The donor ran a larger cloud with other parameters; the taker gets its buffers.
  WeightNetwork<float> donor
      = makeProblem(NetworkArchitecture(), 5000, 17).net.cast<float>();
  Eigen::VectorXf w_donor;
  donor.forward(makeProblem(NetworkArchitecture(), 5000, 17).inputs.cast<float>(),
                w_donor);
  WeightNetwork<float> taker = p.net.cast<float>();
  taker.adoptBuffers(donor);
  Eigen::VectorXf w, g;
  EXPECT_THROW(donor.backward(w_donor, g),
               std::logic_error); // its forward pass is gone
  taker.forward(x, w);
  taker.backward(c, g);
  EXPECT_EQ(w, w_ref);
  EXPECT_EQ(g, g_ref);

  // Another architecture: nothing is taken, results unchanged.
  NetworkArchitecture other;
  other.point_layers = { 16, 64 };
  WeightNetwork<float> stranger = makeProblem(other, 4000, 18).net.cast<float>();
  Eigen::VectorXf w_stranger;
  stranger.forward(makeProblem(other, 4000, 18).inputs.cast<float>(), w_stranger);
  taker.adoptBuffers(stranger);
  taker.forward(x, w);
  EXPECT_EQ(w, w_ref);
}

TEST(WeightNetwork, RejectsBadInputs)
{
  WeightNetwork<double> net;
  net.initialize(1);
  VectorXd w, g;
  EXPECT_THROW(net.backward(VectorXd::Zero(3), g), std::logic_error);
  EXPECT_THROW(net.forward(MatrixXd::Zero(9, 5), w), std::invalid_argument);
  MatrixXd x = MatrixXd::Zero(10, 5);
  x(3, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(net.forward(x, w), std::invalid_argument);
  net.forward(MatrixXd::Zero(10, 0), w);
  EXPECT_EQ(w.size(), 0);
  net.backward(VectorXd::Zero(0), g);
  EXPECT_EQ(g.size(), net.getParameters().size());
  EXPECT_TRUE((g.array() == 0.0).all());
  net.forward(MatrixXd::Zero(10, 5), w);
  EXPECT_THROW(net.backward(VectorXd::Zero(4), g), std::invalid_argument);
  EXPECT_THROW(net.setInputStandardization(VectorXd::Zero(10), VectorXd::Zero(10)),
               std::invalid_argument);
  EXPECT_THROW(net.setParameters(VectorXd::Zero(7)), std::invalid_argument);
}

// ---------------------------------------------------------------- Adam

TEST(Adam, MatchesClosedFormWithBiasCorrection)
{
  AdamOptions opt;
  opt.learning_rate = 0.01;
  opt.beta1 = 0.8;
  opt.beta2 = 0.95;
  opt.epsilon = 1e-6;
  AdamOptimizer<double> adam(3, opt);
  VectorXd theta(3);
  theta << 1.0, -2.0, 0.5;
  VectorXd ref = theta, m = VectorXd::Zero(3), v = VectorXd::Zero(3);
  const double grads[4][3]
      = { { 0.5, -1.0, 0.0 }, { 0.2, 0.3, -4.0 }, { -1.0, 2.0, 1e-3 }, { 0, 0, 0 } };
  for (int t = 1; t <= 4; ++t) {
    const VectorXd g = Eigen::Map<const VectorXd>(grads[t - 1], 3);
    adam.step(theta, g);
    for (int i = 0; i < 3; ++i) {
      m(i) = 0.8 * m(i) + 0.2 * g(i);
      v(i) = 0.95 * v(i) + 0.05 * g(i) * g(i);
      const double mhat = m(i) / (1.0 - std::pow(0.8, t));
      const double vhat = v(i) / (1.0 - std::pow(0.95, t));
      ref(i) -= 0.01 * mhat / (std::sqrt(vhat) + 1e-6);
    }
    EXPECT_LE((theta - ref).cwiseAbs().maxCoeff(), 1e-15) << "step " << t;
    EXPECT_LE((adam.getFirstMoment() - m).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_LE((adam.getSecondMoment() - v).cwiseAbs().maxCoeff(), 1e-15);
  }
  EXPECT_EQ(adam.getStepCount(), 4);
}

TEST(Adam, FirstStepIsLearningRateTimesSign)
{
  // With bias correction the first step is lr * g / (|g| + eps) whatever |g| is.
  AdamOptimizer<double> adam(3);
  VectorXd theta = VectorXd::Zero(3), g(3);
  g << 1e-3, -50.0, 7.0;
  adam.step(theta, g);
  const double eps = AdamOptions().epsilon;
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(theta(i), -1e-3 * g(i) / (std::abs(g(i)) + eps), 1e-18) << i;
  EXPECT_NEAR(theta(1), 1e-3, 1e-12);
}

TEST(Adam, RejectsNonFiniteGradientAndKeepsState)
{
  AdamOptimizer<float> adam(2);
  Eigen::VectorXf theta = Eigen::VectorXf::Ones(2);
  Eigen::VectorXf g(2);
  g << 1.0f, std::numeric_limits<float>::infinity();
  EXPECT_THROW(adam.step(theta, g), std::invalid_argument);
  EXPECT_EQ(adam.getStepCount(), 0);
  EXPECT_EQ(theta, Eigen::VectorXf::Ones(2));
  EXPECT_THROW(adam.step(theta, Eigen::VectorXf::Ones(3)), std::invalid_argument);
}

TEST(Adam, TrainsTheNetworkOnAToyTarget)
{
  // Learn w = sigmoid(2 x_0 - x_1) from 256 points: the loss must fall a lot.
  std::mt19937 rng(7);
  const MatrixXd x = randomMatrix(10, 256, rng, 1.5);
  const VectorXd target = (1.0 + (-(2.0 * x.row(0) - x.row(1)).array()).exp())
                              .inverse()
                              .matrix()
                              .transpose();
  WeightNetwork<double> net;
  net.initialize(3);
  AdamOptions opt;
  opt.learning_rate = 3e-3;
  AdamOptimizer<double> adam(net.getParameters().size(), opt);
  VectorXd w, grad;
  double first = 0.0, last = 0.0;
  for (int it = 0; it < 300; ++it) {
    net.forward(x, w);
    const VectorXd r = w - target;
    last = r.squaredNorm() / 256.0;
    if (it == 0)
      first = last;
    net.backward(2.0 * r / 256.0, grad);
    adam.step(net.parameters(), grad);
  }
  EXPECT_LT(last, 0.1 * first) << "first " << first << " last " << last;
}

} // namespace test_weight_network
