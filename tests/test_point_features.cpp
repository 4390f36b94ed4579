// Point features: closed forms for ideal neighbourhoods and real sampled surfaces.
#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/core/point_features.h>

#include <gtest/gtest.h>

#include <random>

// This file's own namespace: the unity build compiles several test files together.
namespace test_point_features
{

using namespace pcl_wgicp::core;

namespace
{

std::vector<double>
features(const Eigen::Vector3d& p, const Eigen::Vector3d& ev, const Eigen::Vector3d& n)
{
  std::vector<double> out(kNumGeometricFeatures);
  computePointFeatures(p, ev, n, out.data());
  return out;
}

/** Features of a point from the raw covariance of sampled neighbours. */
std::vector<double>
sampledFeatures(
    const std::vector<Eigen::Vector3f, Eigen::aligned_allocator<Eigen::Vector3f>>& pts)
{
  std::vector<int> idx(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i)
    idx[i] = static_cast<int>(i);
  const NeighbourhoodEigen e = decomposeCovariance(
      sampleCovariance(pts, idx.data(), static_cast<int>(idx.size())));
  return features(pts[0].cast<double>(), e.eigenvalues, e.normal);
}

} // namespace

TEST(PointFeatures, NamesAndCounts)
{
  EXPECT_EQ(numPointFeatures(false), 10);
  EXPECT_EQ(numPointFeatures(true), 11);
  const std::vector<std::string> names = pointFeatureNames(true);
  ASSERT_EQ(names.size(), 11u);
  EXPECT_EQ(names[0], "x");
  EXPECT_EQ(names[3], "range");
  EXPECT_EQ(names[7], "normal_z_abs");
  EXPECT_EQ(names[9], "curvature");
  EXPECT_EQ(names[10], "intensity");
  EXPECT_EQ(pointFeatureNames(false).size(), 10u);
}

TEST(PointFeatures, CoordinatesAndRangeAreScaled)
{
  const auto f
      = features({ 3.0, -4.0, 12.0 }, { 1e-4, 2e-4, 3e-4 }, Eigen::Vector3d::UnitZ());
  EXPECT_DOUBLE_EQ(f[0], 0.3);
  EXPECT_DOUBLE_EQ(f[1], -0.4);
  EXPECT_DOUBLE_EQ(f[2], 1.2);
  EXPECT_DOUBLE_EQ(f[3], 1.3); // |p| = 13 m
  EXPECT_NEAR(f[8], std::log(6e-4 + kEigenSumFloor), 1e-12);
}

TEST(PointFeatures, IdealShapes)
{
  const Eigen::Vector3d p(1, 2, 3);
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  // A line: one non-zero eigenvalue.
  auto f = features(p, { 0.0, 0.0, 2.0 }, z);
  EXPECT_DOUBLE_EQ(f[4], 1.0);
  EXPECT_DOUBLE_EQ(f[5], 0.0);
  EXPECT_DOUBLE_EQ(f[6], 0.0);
  EXPECT_DOUBLE_EQ(f[9], 0.0);
  // A plane.
  f = features(p, { 0.0, 1.5, 1.5 }, z);
  EXPECT_DOUBLE_EQ(f[4], 0.0);
  EXPECT_DOUBLE_EQ(f[5], 1.0);
  EXPECT_DOUBLE_EQ(f[6], 0.0);
  // An isotropic blob.
  f = features(p, { 0.7, 0.7, 0.7 }, z);
  EXPECT_DOUBLE_EQ(f[6], 1.0);
  EXPECT_NEAR(f[9], 1.0 / 3.0, 1e-15);
  // The general case, against the formulas, and the three shape values sum to 1.
  f = features(p, { 0.1, 0.3, 0.6 }, Eigen::Vector3d(0.6, 0.0, -0.8));
  EXPECT_NEAR(f[4], 0.5, 1e-15);
  EXPECT_NEAR(f[5], 1.0 / 3.0, 1e-15);
  EXPECT_NEAR(f[6], 1.0 / 6.0, 1e-15);
  EXPECT_NEAR(f[4] + f[5] + f[6], 1.0, 1e-15);
  EXPECT_NEAR(f[7], 0.8, 1e-15);
  EXPECT_NEAR(f[9], 0.1, 1e-15);
}

TEST(PointFeatures, DegenerateNeighbourhoodStaysFinite)
{
  const auto f = features({ 0, 0, 0 }, { 0.0, 0.0, 0.0 }, Eigen::Vector3d::UnitZ());
  for (const double v : f)
    EXPECT_TRUE(std::isfinite(v));
  EXPECT_DOUBLE_EQ(f[6], 1.0);
  EXPECT_NEAR(f[8], std::log(kEigenSumFloor), 1e-12);
  // Slightly negative eigenvalues (round-off) are clamped, not propagated.
  const auto g = features({ 1, 0, 0 }, { -1e-18, 0.5, 1.0 }, Eigen::Vector3d::UnitZ());
  EXPECT_DOUBLE_EQ(g[6], 0.0);
  EXPECT_DOUBLE_EQ(g[5], 0.5);
}

TEST(PointFeatures, SampledGroundWallAndPole)
{
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::normal_distribution<float> noise(0.0f, 0.002f);
  std::vector<Eigen::Vector3f, Eigen::aligned_allocator<Eigen::Vector3f>> ground, wall,
      pole;
  for (int i = 0; i < 200; ++i) {
    ground.emplace_back(5.0f + u(rng), u(rng), -1.7f + noise(rng));
    wall.emplace_back(8.0f + noise(rng), u(rng), u(rng));
    pole.emplace_back(3.0f + noise(rng), 2.0f + noise(rng), 2.0f * u(rng));
  }
  const auto g = sampledFeatures(ground);
  // A square patch: planarity is 1 up to the sampling's anisotropy; no scatter.
  EXPECT_GT(g[5], 0.7) << "ground is planar";
  EXPECT_LT(g[6], 0.001) << "ground has no volume";
  EXPECT_GT(g[7], 0.99) << "ground normal is vertical";
  EXPECT_LT(g[9], 0.01);
  const auto w = sampledFeatures(wall);
  EXPECT_GT(w[5], 0.7) << "a wall is planar";
  EXPECT_LT(w[6], 0.001) << "a wall has no volume";
  EXPECT_LT(w[7], 0.05) << "a wall's normal is horizontal";
  const auto p = sampledFeatures(pole);
  EXPECT_GT(p[4], 0.9) << "a pole is linear";
}

TEST(PointFeatures, IntensityIsAppendedAndFloatWorks)
{
  float out[11];
  computePointFeatures(Eigen::Vector3d(10, 0, 0),
                       Eigen::Vector3d(0.1, 0.3, 0.6),
                       Eigen::Vector3d::UnitZ(),
                       0.42,
                       out);
  EXPECT_FLOAT_EQ(out[0], 1.0f);
  EXPECT_FLOAT_EQ(out[3], 1.0f);
  EXPECT_FLOAT_EQ(out[7], 1.0f);
  EXPECT_FLOAT_EQ(out[10], 0.42f);
}

} // namespace test_point_features
