// PointWeightEstimation: sizes, ranges, invalid points, model handling, and
// covariances identical to the ones the registration computes itself.
#include <pcl_wgicp/core/cell_neighbourhoods.h>
#include <pcl_wgicp/core/point_features.h>
#include <pcl_wgicp/core/training_losses.h>
#include <pcl_wgicp/model_path.h>
#include <pcl_wgicp/point_weight_estimation.h>
#include <pcl_wgicp/wgicp.h>

#include <gtest/gtest.h>
#include <pcl/common/transforms.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include <unistd.h>

// This file's own namespace: the unity build compiles several test files together.
namespace test_point_weight_estimation
{

using pcl_wgicp::PointWeight;
using pcl_wgicp::PointWeightEstimation;
namespace core = pcl_wgicp::core;

namespace
{

/** A small street: ground, a wall, a pole and some vegetation-like scatter. */
template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr
makeScene(int n, std::uint32_t seed)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  typename pcl::PointCloud<PointT>::Ptr cloud(new pcl::PointCloud<PointT>);
  for (int i = 0; i < n; ++i) {
    PointT p;
    const int kind = i % 4;
    if (kind == 0 || kind == 1) { // ground
      p.x = 15.0f * u(rng);
      p.y = 15.0f * u(rng);
      p.z = -1.7f + noise(rng);
    } else if (kind == 2) { // wall
      p.x = 8.0f + noise(rng);
      p.y = 10.0f * u(rng);
      p.z = -1.7f + 2.0f * (1.0f + u(rng));
    } else if (i % 8 == 3) { // pole
      p.x = 3.0f + 0.05f * u(rng);
      p.y = -4.0f + 0.05f * u(rng);
      p.z = -1.7f + 2.5f * (1.0f + u(rng));
    } else { // scatter
      p.x = -6.0f + u(rng);
      p.y = 5.0f + u(rng);
      p.z = 0.5f * u(rng);
    }
    if constexpr (pcl::traits::has_field<PointT, pcl::fields::intensity>::value)
      p.intensity = 0.5f * (1.0f + u(rng));
    cloud->push_back(p);
  }
  return cloud;
}

core::Model
makeModel(bool with_intensity,
          std::uint32_t seed = 3,
          core::FeatureNeighbourhood neighbourhood
          = core::FeatureNeighbourhood::nearest)
{
  core::NetworkArchitecture arch;
  arch.input_dim = core::numPointFeatures(with_intensity);
  core::WeightNetwork<double> net(arch);
  net.initialize(seed);
  // A non-trivial output layer so weights vary across points.
  const int last = arch.numLayers() - 1;
  const Eigen::Index off = arch.weightOffset(last);
  net.parameters().segment(off, arch.biasOffset(last) - off) *= 30.0;
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(arch.input_dim);
  Eigen::VectorXd std = Eigen::VectorXd::Constant(arch.input_dim, 0.5);
  mean(8) = -6.0; // log eigen-sum of ~1e-3 m^2 neighbourhoods
  std(8) = 2.0;
  net.setInputStandardization(mean, std);
  return core::makeModel(
      net, core::pointFeatureNames(with_intensity, neighbourhood), "test model");
}

/** The model with its (affine) output layer rescaled so that the logits on these
 * features have mean 0 and standard deviation 2: weights spread over (0, 1). */
core::Model
spreadOutputs(core::Model model, const Eigen::MatrixXf& features)
{
  core::WeightNetwork<double> net = core::makeNetwork<double>(model);
  Eigen::VectorXd w;
  net.forward(features.cast<double>(), w);
  const Eigen::ArrayXd z = (w.array() / (1.0 - w.array())).log();
  const double scale = 2.0 / std::sqrt((z - z.mean()).square().mean());
  const core::NetworkArchitecture& arch = model.architecture;
  const int last = arch.numLayers() - 1;
  const Eigen::Index off = arch.weightOffset(last);
  model.parameters.segment(off, arch.biasOffset(last) - off) *= scale;
  double& b = model.parameters(arch.biasOffset(last));
  b = scale * (b - z.mean());
  return model;
}

struct ScopedEnv {
  ScopedEnv(const char* name, const std::string& value) : name_(name)
  {
    if (const char* old = std::getenv(name)) {
      had_ = true;
      old_ = old;
    }
    ::setenv(name, value.c_str(), 1);
  }
  ~ScopedEnv()
  {
    if (had_)
      ::setenv(name_, old_.c_str(), 1);
    else
      ::unsetenv(name_);
  }
  const char* name_;
  bool had_ = false;
  std::string old_;
};

} // namespace

TEST(PointWeightEstimation, OutputSizeAndRange)
{
  const auto cloud = makeScene<pcl::PointXYZ>(4000, 1);
  PointWeightEstimation<pcl::PointXYZ> est;
  est.setModel(makeModel(false));
  est.setInputCloud(cloud);
  pcl::PointCloud<PointWeight> out;
  est.compute(out);
  est.setModel(spreadOutputs(makeModel(false), est.getFeatures()));
  est.compute(out);
  ASSERT_EQ(out.size(), cloud->size());
  EXPECT_TRUE(out.is_dense);
  float lo = 1.0f, hi = 0.0f;
  for (const auto& w : out) {
    ASSERT_TRUE(std::isfinite(w.weight));
    EXPECT_GE(w.weight, 0.0f);
    EXPECT_LE(w.weight, 1.0f);
    lo = std::min(lo, w.weight);
    hi = std::max(hi, w.weight);
  }
  EXPECT_GT(hi - lo, 0.5f) << "weights should depend on the point";
  ASSERT_TRUE(est.getCovariances());
  EXPECT_EQ(est.getCovariances()->size(), cloud->size());

  // A subset of indices: one output per index, and the network saw exactly them.
  pcl::IndicesPtr indices(new pcl::Indices);
  for (int i = 0; i < 4000; i += 3)
    indices->push_back(i);
  est.setIndices(indices);
  est.compute(out);
  EXPECT_EQ(out.size(), indices->size());
  EXPECT_EQ(out.width, indices->size());
  EXPECT_EQ(est.getFeatureIndices().size(), indices->size());
  EXPECT_EQ(est.getCovariances()->size(), cloud->size())
      << "covariances cover the cloud";
}

TEST(PointWeightEstimation, WeightsAreTheNetworkOnTheFeatures)
{
  const auto cloud = makeScene<pcl::PointXYZ>(3000, 2);
  const core::Model model = makeModel(false);
  PointWeightEstimation<pcl::PointXYZ> est;
  est.setModel(model);
  est.setInputCloud(cloud);
  pcl::PointCloud<PointWeight> out;
  est.compute(out);
  const Eigen::MatrixXf& x = est.getFeatures();
  ASSERT_EQ(x.rows(), 10);
  ASSERT_EQ(x.cols(), 3000);
  core::WeightNetwork<float> net = core::makeNetwork<float>(model);
  Eigen::VectorXf w;
  net.forward(x, w);
  // By default the outputs go through the rejection transform the model was
  // trained with, sigmoid((w - mean) / std); without it they are the network's.
  ASSERT_TRUE(est.getWeightNormalization());
  const Eigen::VectorXd expected = core::sigmoidRejection(w.cast<double>()).weights;
  for (int i = 0; i < 3000; ++i)
    ASSERT_EQ(out[i].weight, static_cast<float>(expected(i))) << i;
  est.setWeightNormalization(false);
  pcl::PointCloud<PointWeight> raw;
  est.compute(raw);
  for (int i = 0; i < 3000; ++i)
    ASSERT_EQ(raw[i].weight, w(i)) << i;
  // A ground point: planar with a vertical normal; range and height as built.
  const int g = 0;
  EXPECT_GT(x(5, g), 0.5f);
  EXPECT_GT(x(7, g), 0.99f);
  EXPECT_NEAR(x(2, g), -0.17f, 0.01f);
  EXPECT_NEAR(x(3, g), (*cloud)[g].getVector3fMap().norm() / 10.0f, 1e-6f);
}

// A cell model (features cell_*): the shape features come from the cell blocks, no
// kd-tree or covariances are built, and a registration that rejects by these weights
// computes the covariances of the kept points only, with the pose it gets from every
// covariance.
TEST(PointWeightEstimation, CellModelNeedsNoNeighbourSearch)
{
  const auto cloud = makeScene<pcl::PointXYZ>(3000, 2);
  const core::Model model = makeModel(false, 3, core::FeatureNeighbourhood::cells);
  PointWeightEstimation<pcl::PointXYZ> est;
  est.setModel(model);
  est.setNumberOfThreads(2);
  est.setInputCloud(cloud);
  pcl::PointCloud<PointWeight> out;
  est.compute(out);
  ASSERT_EQ(out.size(), cloud->size());
  EXPECT_FALSE(est.getCovariances());
  EXPECT_FALSE(est.getSearchTree());
  core::KdTree::Points points;
  for (const auto& p : *cloud)
    points.push_back(p.getVector3fMap());
  std::vector<core::NeighbourhoodEigen> eigen;
  std::vector<double> offsets;
  core::computeCellNeighbourhoods(points, core::kFeatureCellSize, 1, eigen, &offsets);
  const Eigen::MatrixXf& x = est.getFeatures();
  ASSERT_EQ(x.cols(), 3000);
  std::vector<float> f(10);
  for (int i = 0; i < 3000; i += 11) {
    core::computePointFeatures(
        points[i].cast<double>(), eigen[i].eigenvalues, eigen[i].normal, f.data());
    f[core::kCellPlaneOffsetFeature] = static_cast<float>(offsets[i]);
    for (int r = 0; r < 10; ++r)
      ASSERT_EQ(x(r, i), f[r]) << "feature " << r << " of point " << i;
  }
  core::WeightNetwork<float> net = core::makeNetwork<float>(model);
  Eigen::VectorXf w;
  net.forward(x, w);
  const Eigen::VectorXd expected = core::sigmoidRejection(w.cast<double>()).weights;
  for (int i = 0; i < 3000; ++i)
    ASSERT_EQ(out[i].weight, static_cast<float>(expected(i))) << i;

  // The same cloud moved is the source; the weights of both drop half of each.
  pcl::PointCloud<pcl::PointXYZ>::Ptr moved(new pcl::PointCloud<pcl::PointXYZ>);
  Eigen::Affine3f T = Eigen::Affine3f::Identity();
  T.translate(Eigen::Vector3f(0.3f, -0.2f, 0.05f));
  T.rotate(Eigen::AngleAxisf(0.03f, Eigen::Vector3f::UnitZ()));
  pcl::transformPointCloud(*cloud, *moved, T);
  pcl::PointCloud<PointWeight> moved_weights;
  est.setInputCloud(moved);
  est.compute(moved_weights);
  using Reg = pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ,
                                                                  pcl::PointXYZ>;
  Reg reg, all;
  for (Reg* r : { &reg, &all }) {
    r->setNumberOfThreads(2);
    r->setRejectionRatio(0.5);
    r->setMaxCorrespondenceDistance(1.0);
    r->setInputSource(moved);
    r->setInputTarget(cloud);
    r->setSourceWeights(moved_weights.makeShared());
    r->setTargetWeights(out.makeShared());
  }
  pcl::PointCloud<pcl::PointXYZ> aligned;
  all.setRejectionRatio(0.0); // every covariance, handed to the rejecting one below
  all.align(aligned);
  all.setRejectionRatio(0.5);
  all.setSourceCovariances(all.getSourceCovariances());
  all.setTargetCovariances(all.getTargetCovariances());
  all.align(aligned);
  reg.align(aligned);
  ASSERT_TRUE(reg.hasConverged());
  EXPECT_EQ(reg.getFinalTransformation(), all.getFinalTransformation());
  std::size_t computed = 0;
  for (const auto& c : *reg.getSourceCovariances())
    computed += c.allFinite() ? 1 : 0;
  EXPECT_EQ(computed, 1500u);
  EXPECT_LT(
      (reg.getFinalTransformation() * T.matrix() - Eigen::Matrix4f::Identity()).norm(),
      0.01f);
}

TEST(PointWeightEstimation, InvalidPointsGiveNaN)
{
  auto cloud = makeScene<pcl::PointXYZ>(2000, 3);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (const int i : { 5, 17, 1999 }) {
    (*cloud)[i].x = nan;
  }
  (*cloud)[100].z = std::numeric_limits<float>::infinity();
  cloud->is_dense = false;
  PointWeightEstimation<pcl::PointXYZ> est;
  est.setModel(makeModel(false));
  est.setInputCloud(cloud);
  pcl::PointCloud<PointWeight> out;
  est.compute(out);
  ASSERT_EQ(out.size(), cloud->size());
  EXPECT_FALSE(out.is_dense);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const bool invalid = i == 5 || i == 17 || i == 1999 || i == 100;
    EXPECT_EQ(std::isnan(out[i].weight), invalid) << i;
    if (!invalid) {
      EXPECT_GE(out[i].weight, 0.0f);
      EXPECT_LE(out[i].weight, 1.0f);
    }
  }
  EXPECT_EQ(est.getFeatureIndices().size(), cloud->size() - 4);
  EXPECT_TRUE((*est.getCovariances())[5].isIdentity());
}

TEST(PointWeightEstimation, CovariancesEqualTheRegistrations)
{
  const auto source = makeScene<pcl::PointXYZ>(3000, 4);
  pcl::PointCloud<pcl::PointXYZ>::Ptr target(new pcl::PointCloud<pcl::PointXYZ>);
  Eigen::Affine3f motion = Eigen::Affine3f::Identity();
  motion.translate(Eigen::Vector3f(0.2f, -0.1f, 0.0f));
  motion.rotate(Eigen::AngleAxisf(0.02f, Eigen::Vector3f::UnitZ()));
  pcl::transformPointCloud(*source, *target, motion);
  (*target)[7].x = std::numeric_limits<float>::quiet_NaN();

  for (const int k : { 20, 10 }) {
    SCOPED_TRACE(k);
    PointWeightEstimation<pcl::PointXYZ> est;
    est.setModel(makeModel(false));
    est.setKSearch(k);
    est.setNumberOfThreads(2);
    pcl::PointCloud<PointWeight> weights;
    est.setInputCloud(source);
    est.compute(weights);
    const auto source_cov = est.getCovariances();
    est.setInputCloud(target);
    est.compute(weights);
    const auto target_cov = est.getCovariances();
    ASSERT_NE(source_cov, target_cov) << "each compute hands out a new vector";

    pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>
        reg;
    reg.setCorrespondenceRandomness(k);
    reg.setInputSource(source);
    reg.setInputTarget(target);
    pcl::PointCloud<pcl::PointXYZ> aligned;
    reg.align(aligned);
    ASSERT_TRUE(reg.getSourceCovariances());
    ASSERT_TRUE(reg.getTargetCovariances());
    ASSERT_EQ(reg.getSourceCovariances()->size(), source_cov->size());
    ASSERT_EQ(reg.getTargetCovariances()->size(), target_cov->size());
    for (std::size_t i = 0; i < source_cov->size(); ++i)
      ASSERT_EQ((*reg.getSourceCovariances())[i], (*source_cov)[i]) << "source " << i;
    for (std::size_t i = 0; i < target_cov->size(); ++i)
      ASSERT_EQ((*reg.getTargetCovariances())[i], (*target_cov)[i]) << "target " << i;

    // Handing them over changes nothing in the result.
    pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>
        reg2;
    reg2.setCorrespondenceRandomness(k);
    reg2.setInputSource(source);
    reg2.setInputTarget(target);
    reg2.setSourceCovariances(source_cov);
    reg2.setTargetCovariances(target_cov);
    reg2.align(aligned);
    EXPECT_EQ(reg2.getFinalTransformation(), reg.getFinalTransformation());
  }
}

TEST(PointWeightEstimation, IdenticalForOneAndTwoThreads)
{
  const auto cloud = makeScene<pcl::PointXYZ>(5000, 5);
  pcl::PointCloud<PointWeight> a, b, c;
  PointWeightEstimation<pcl::PointXYZ> est;
  est.setModel(makeModel(false));
  est.setInputCloud(cloud);
  est.setNumberOfThreads(1);
  est.compute(a);
  const auto cov1 = est.getCovariances();
  est.setNumberOfThreads(2);
  est.compute(b);
  est.compute(c);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].weight, b[i].weight) << i;
    ASSERT_EQ(b[i].weight, c[i].weight) << i;
    ASSERT_EQ((*cov1)[i], (*est.getCovariances())[i]) << i;
  }
}

TEST(PointWeightEstimation, FreshEstimatorsTakeOverBuffersAndAgree)
{
  // Estimators built in a loop reuse a destroyed one's buffers
  // (core/estimator_buffers.h); the weights and covariances must be exactly those of
  // one reused estimator, also when the clouds shrink and grow.
  PointWeightEstimation<pcl::PointXYZ> reused;
  reused.setModel(makeModel(false));
  for (const int n : { 4000, 1500, 6000 }) {
    const auto cloud = makeScene<pcl::PointXYZ>(n, 30 + n);
    pcl::PointCloud<PointWeight> expected, got;
    reused.setInputCloud(cloud);
    reused.compute(expected);
    PointWeightEstimation<pcl::PointXYZ>::MatricesVectorConstPtr covariances;
    {
      PointWeightEstimation<pcl::PointXYZ> fresh;
      fresh.setModel(makeModel(false));
      fresh.setInputCloud(cloud);
      fresh.compute(got);
      covariances = fresh.getCovariances(); // outlives the estimator
    }
    ASSERT_EQ(expected.size(), got.size());
    for (std::size_t i = 0; i < got.size(); ++i)
      ASSERT_EQ(expected[i].weight, got[i].weight) << n << " " << i;
    ASSERT_EQ(*covariances, *reused.getCovariances());
  }
}

TEST(PointWeightEstimation, IntensityModelAndOutputTypes)
{
  const auto cloud = makeScene<pcl::PointXYZI>(2000, 6);
  // An intensity model on a type without intensity fails clearly.
  PointWeightEstimation<pcl::PointXYZ> xyz_est;
  xyz_est.setModel(makeModel(true));
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::copyPointCloud(*cloud, *xyz);
  xyz_est.setInputCloud(xyz);
  pcl::PointCloud<PointWeight> out;
  xyz_est.compute(out);
  EXPECT_TRUE(out.empty());

  // With intensity: 11 features, the last one the intensity.
  PointWeightEstimation<pcl::PointXYZI, pcl_wgicp::PointXYZIW> est;
  est.setModel(makeModel(true));
  est.setInputCloud(cloud);
  pcl::PointCloud<pcl_wgicp::PointXYZIW> xyziw;
  est.compute(xyziw);
  ASSERT_EQ(xyziw.size(), cloud->size());
  ASSERT_EQ(est.getFeatures().rows(), 11);
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    EXPECT_EQ(xyziw[i].x, (*cloud)[i].x);
    EXPECT_EQ(xyziw[i].intensity, (*cloud)[i].intensity);
    EXPECT_GE(xyziw[i].weight, 0.0f);
    EXPECT_LE(xyziw[i].weight, 1.0f);
    EXPECT_EQ(est.getFeatures()(10, static_cast<Eigen::Index>(i)),
              (*cloud)[i].intensity);
  }

  // A geometric model on XYZI ignores the intensity.
  PointWeightEstimation<pcl::PointXYZI> geo;
  geo.setModel(makeModel(false));
  geo.setInputCloud(cloud);
  geo.compute(out);
  EXPECT_EQ(out.size(), cloud->size());
  EXPECT_EQ(geo.getFeatures().rows(), 10);
}

TEST(PointWeightEstimation, ModelHandling)
{
  const auto cloud = makeScene<pcl::PointXYZ>(500, 7);
  const auto dir = std::filesystem::temp_directory_path()
                   / ("pcl_wgicp_pwe_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  ScopedEnv env("PCL_WGICP_MODEL_DIR", dir.string());

  // No model: the default is looked up; without one compute fails and outputs nothing.
  bool default_exists = true;
  try {
    pcl_wgicp::resolveModelPath();
  } catch (const core::ModelError&) {
    default_exists = false;
  }
  {
    PointWeightEstimation<pcl::PointXYZ> est;
    EXPECT_FALSE(est.hasModel());
    est.setInputCloud(cloud);
    pcl::PointCloud<PointWeight> out;
    est.compute(out);
    EXPECT_EQ(est.hasModel(), default_exists);
    EXPECT_EQ(out.empty(), !default_exists);
  }

  // A default model placed in $PCL_WGICP_MODEL_DIR is found by name.
  const core::Model model = makeModel(false, 11);
  core::saveModel(model, (dir / pcl_wgicp::kDefaultModelFileName).string());
  {
    PointWeightEstimation<pcl::PointXYZ> est;
    est.setInputCloud(cloud);
    pcl::PointCloud<PointWeight> out;
    est.compute(out);
    ASSERT_TRUE(est.hasModel());
    EXPECT_EQ(est.getModel().parameters, model.parameters);
    EXPECT_EQ(out.size(), cloud->size());
  }

  // Explicit paths: a good file loads, a corrupt one throws with the file's name.
  PointWeightEstimation<pcl::PointXYZ> est;
  est.setModel((dir / pcl_wgicp::kDefaultModelFileName).string());
  EXPECT_TRUE(est.hasModel());
  const std::string bad = (dir / "bad.wgnn").string();
  std::ofstream(bad) << "WGICPNET and then nothing useful";
  try {
    est.setModel(bad);
    ADD_FAILURE() << "a corrupt model was accepted";
  } catch (const core::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.wgnn"), std::string::npos) << e.what();
  }
  // A model for other features is refused.
  core::Model other = model;
  other.feature_names[9] = "eigen_entropy";
  EXPECT_THROW(est.setModel(other), core::ModelError);
  std::filesystem::remove_all(dir);

  // Bad parameters fail in compute.
  PointWeightEstimation<pcl::PointXYZ> small;
  small.setModel(model);
  small.setKSearch(2);
  small.setInputCloud(cloud);
  pcl::PointCloud<PointWeight> out;
  small.compute(out);
  EXPECT_TRUE(out.empty());
  small.setKSearch(501); // more than the cloud has
  small.compute(out);
  EXPECT_TRUE(out.empty());
}

} // namespace test_point_weight_estimation
