// The first-stage neighbourhoods (core/cell_neighbourhoods.h): against a brute-force
// block covariance, on ideal surfaces, and independent of threads and point order; the
// partial covariances (core::computeMissingCovariances) against the full ones.
#include <pcl_wgicp/core/cell_neighbourhoods.h>
#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/core/point_features.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

// This file's own namespace: the unity build compiles several test files together.
namespace test_cell_neighbourhoods
{

using namespace pcl_wgicp::core;

namespace
{

/** A street-like scene: ground, two walls, a pole and scattered points. */
KdTree::Points
scene(std::uint32_t seed, std::size_t scattered = 300)
{
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  KdTree::Points pts;
  for (int i = 0; i < 1500; ++i) // ground
    pts.emplace_back(15.0f * u(rng), 15.0f * u(rng), -1.7f + noise(rng));
  for (int i = 0; i < 800; ++i) { // walls
    pts.emplace_back(15.0f * u(rng), 6.0f + noise(rng), 1.0f + 2.0f * u(rng));
    pts.emplace_back(15.0f * u(rng), -6.0f + noise(rng), 1.0f + 2.0f * u(rng));
  }
  for (int i = 0; i < 200; ++i) // a pole
    pts.emplace_back(3.3f + noise(rng), 2.2f + noise(rng), 1.5f * u(rng));
  for (std::size_t i = 0; i < scattered; ++i)
    pts.emplace_back(15.0f * u(rng), 6.0f * u(rng), 2.0f * u(rng));
  return pts;
}

/** The block of point i by brute force: every finite point whose cell
 * (floor((p - origin) / cell), origin the first finite point) is within one cell of
 * point i's along each axis; its covariance, and its centroid in `mean`. */
Eigen::Matrix3d
bruteForceBlock(const KdTree::Points& pts,
                std::size_t i,
                double cell,
                Eigen::Vector3d* centroid = nullptr)
{
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (const auto& p : pts)
    if (p.allFinite()) {
      origin = p.cast<double>();
      break;
    }
  const auto cellOf = [&](const Eigen::Vector3f& p) {
    return ((p.cast<double>() - origin) / cell).array().floor().eval();
  };
  const Eigen::Array3d c = cellOf(pts[i]);
  std::vector<Eigen::Vector3d> members;
  for (const auto& p : pts)
    if (p.allFinite() && ((cellOf(p) - c).abs() <= 1.0).all())
      members.push_back(p.cast<double>());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& m : members)
    mean += m;
  mean /= static_cast<double>(members.size());
  if (centroid)
    *centroid = mean;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& m : members)
    cov += (m - mean) * (m - mean).transpose();
  return cov / static_cast<double>(members.size());
}

} // namespace

TEST(CellNeighbourhoods, EqualTheBruteForceBlockCovariance)
{
  KdTree::Points pts = scene(3);
  pts[17] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  std::vector<NeighbourhoodEigen> eigen;
  std::vector<double> offsets;
  computeCellNeighbourhoods(pts, kFeatureCellSize, 2, eigen, &offsets);
  ASSERT_EQ(eigen.size(), pts.size());
  ASSERT_EQ(offsets.size(), pts.size());
  for (std::size_t i = 0; i < pts.size(); i += 7) {
    if (!pts[i].allFinite())
      continue;
    Eigen::Vector3d centroid;
    const NeighbourhoodEigen expected
        = decomposeCovariance(bruteForceBlock(pts, i, kFeatureCellSize, &centroid));
    ASSERT_NEAR(offsets[i],
                std::abs(eigen[i].normal.dot(pts[i].cast<double>() - centroid)),
                1e-9)
        << "plane offset of point " << i;
    for (int j = 0; j < 3; ++j)
      ASSERT_NEAR(eigen[i].eigenvalues[j], expected.eigenvalues[j], 1e-9)
          << "point " << i << " eigenvalue " << j;
    if (expected.eigenvalues[1] - expected.eigenvalues[0] > 1e-3) {
      ASSERT_NEAR(std::abs(eigen[i].normal.dot(expected.normal)), 1.0, 1e-6)
          << "point " << i;
    }
  }
  // The invalid point: the default entry.
  EXPECT_EQ(eigen[17].eigenvalues, Eigen::Vector3d::Zero());
  EXPECT_EQ(offsets[17], 0.0);
}

TEST(CellNeighbourhoods, SeeGroundWallsAndPoleAsTheyAre)
{
  const KdTree::Points pts = scene(5, 0);
  std::vector<NeighbourhoodEigen> eigen;
  computeCellNeighbourhoods(pts, kFeatureCellSize, 1, eigen);
  std::vector<double> f(kNumGeometricFeatures);
  // Ground point far from the walls: flat (no spread along the normal), normal up.
  const auto ground = [&](std::size_t i) {
    return std::abs(pts[i].y()) < 4.0f && pts[i].z() < -1.5f;
  };
  int checked = 0;
  for (std::size_t i = 0; i < 1500; ++i) {
    if (!ground(i) || (pts[i].head<2>() - Eigen::Vector2f(3.3f, 2.2f)).norm() < 3.0f)
      continue;
    computePointFeatures(
        pts[i].cast<double>(), eigen[i].eigenvalues, eigen[i].normal, f.data());
    EXPECT_LT(f[6], 1e-3) << "scattering of ground point " << i;
    EXPECT_GT(f[7], 0.99) << "|n.z| of ground point " << i;
    ++checked;
  }
  EXPECT_GT(checked, 300);
  // Wall points in the middle of the wall: planar, normal horizontal.
  for (std::size_t i = 1500; i < 3100; i += 2)
    if (pts[i].z() > 0.5f && pts[i].z() < 2.0f) { // blocks clear of the ground
      computePointFeatures(
          pts[i].cast<double>(), eigen[i].eigenvalues, eigen[i].normal, f.data());
      EXPECT_LT(f[7], 0.05) << "|n.z| of wall point " << i;
    }
  // The pole's points are far from the plane of a ground block they fall in; the
  // ground's own points are on it.
  std::vector<double> offsets;
  computeCellNeighbourhoods(pts, kFeatureCellSize, 1, eigen, &offsets);
  for (std::size_t i = 0; i < 1500; ++i)
    if (ground(i) && std::abs(pts[i].y()) < 3.0f
        && (pts[i].head<2>() - Eigen::Vector2f(3.3f, 2.2f)).norm() > 3.0f) {
      EXPECT_LT(offsets[i], 0.05) << "ground point " << i;
    }
  // Pole points above the ground's block: linear.
  for (std::size_t i = 3100; i < 3300; ++i)
    if (pts[i].z() > 0.5f) {
      computePointFeatures(
          pts[i].cast<double>(), eigen[i].eigenvalues, eigen[i].normal, f.data());
      EXPECT_GT(f[4], 0.9) << "linearity of pole point " << i;
    }
}

TEST(CellNeighbourhoods, DoNotDependOnThreadsAndBarelyOnOrder)
{
  const KdTree::Points pts = scene(7);
  std::vector<NeighbourhoodEigen> one, two;
  computeCellNeighbourhoods(pts, kFeatureCellSize, 1, one);
  computeCellNeighbourhoods(pts, kFeatureCellSize, 2, two);
  for (std::size_t i = 0; i < pts.size(); ++i)
    ASSERT_EQ(one[i].eigenvalues, two[i].eigenvalues) << i;

  // Reversed, the origin (the first point) moves the grid: a different block
  // partition, so compare the same partition by keeping the first point first.
  KdTree::Points shuffled = pts;
  std::mt19937 rng(1);
  std::shuffle(shuffled.begin() + 1, shuffled.end(), rng);
  std::vector<NeighbourhoodEigen> again;
  computeCellNeighbourhoods(shuffled, kFeatureCellSize, 2, again);
  for (std::size_t i = 0; i < shuffled.size(); ++i) {
    const auto it = std::find(pts.begin(), pts.end(), shuffled[i]);
    const std::size_t j = static_cast<std::size_t>(it - pts.begin());
    ASSERT_NEAR(again[i].eigenvalues[0], one[j].eigenvalues[0], 1e-12) << i;
    ASSERT_NEAR(again[i].eigenvalues[2], one[j].eigenvalues[2], 1e-12) << i;
  }
}

TEST(CellNeighbourhoods, IsolatedAndDegenerateInputsAreHandled)
{
  std::vector<NeighbourhoodEigen> eigen;
  computeCellNeighbourhoods(KdTree::Points(), kFeatureCellSize, 2, eigen);
  EXPECT_TRUE(eigen.empty());
  // One point, a far point (beyond the key range) and coincident points.
  KdTree::Points pts{ Eigen::Vector3f(1, 2, 3),
                      Eigen::Vector3f(5e6f, 0, 0),
                      Eigen::Vector3f(-9, -9, -9),
                      Eigen::Vector3f(-9, -9, -9) };
  computeCellNeighbourhoods(pts, kFeatureCellSize, 2, eigen);
  ASSERT_EQ(eigen.size(), 4u);
  for (const auto& e : eigen) {
    EXPECT_TRUE(e.eigenvalues.allFinite());
    EXPECT_LT(e.eigenvalues.maxCoeff(), 1e-9);
    EXPECT_NEAR(e.normal.norm(), 1.0, 1e-9);
  }
  // A bad cell size gives the default entries, never NaN.
  computeCellNeighbourhoods(pts, 0.0, 2, eigen);
  EXPECT_EQ(eigen[0].eigenvalues, Eigen::Vector3d::Zero());
}

TEST(CellNeighbourhoods, FeatureNamesSayWhichNeighbourhood)
{
  FeatureNeighbourhood nb = FeatureNeighbourhood::nearest;
  bool intensity = true;
  ASSERT_TRUE(parseFeatureNames(
      pointFeatureNames(false, FeatureNeighbourhood::cells), nb, intensity));
  EXPECT_EQ(nb, FeatureNeighbourhood::cells);
  EXPECT_FALSE(intensity);
  EXPECT_EQ(pointFeatureNames(false, FeatureNeighbourhood::cells)[4], "cell_linearity");
  EXPECT_EQ(
      pointFeatureNames(false, FeatureNeighbourhood::cells)[kCellPlaneOffsetFeature],
      "cell_plane_offset");
  ASSERT_TRUE(parseFeatureNames(pointFeatureNames(true), nb, intensity));
  EXPECT_EQ(nb, FeatureNeighbourhood::nearest);
  EXPECT_TRUE(intensity);
  std::vector<std::string> mixed = pointFeatureNames(false);
  mixed[5] = "cell_planarity";
  EXPECT_FALSE(parseFeatureNames(mixed, nb, intensity));
}

TEST(MissingCovariances, EqualTheFullOnesWhereComputedAndLeaveTheRest)
{
  KdTree::Points pts = scene(11);
  pts[3] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  KdTree tree;
  tree.build(pts);
  Matrix3dVector full;
  ASSERT_TRUE(computeCovariances(tree, pts, 20, 1e-3, 2, full));
  std::vector<int> wanted;
  for (int i = 0; i < static_cast<int>(pts.size()); i += 3)
    wanted.push_back(i);
  Matrix3dVector partial(pts.size(), uncomputedCovariance());
  ASSERT_TRUE(computeMissingCovariances(tree, pts, wanted, 20, 1e-3, 2, partial));
  std::vector<char> is_wanted(pts.size(), 0);
  for (const int i : wanted)
    is_wanted[i] = 1;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    if (is_wanted[i] && pts[i].allFinite()) {
      ASSERT_EQ(partial[i], full[i]) << i; // the same neighbours, bit for bit
    } else {
      ASSERT_FALSE(partial[i].allFinite()) << i;
    }
  }
  // Entries already there are not recomputed: a marker survives.
  partial[0] = 7.0 * Eigen::Matrix3d::Identity();
  std::vector<int> all(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i)
    all[i] = static_cast<int>(i);
  ASSERT_TRUE(computeMissingCovariances(tree, pts, all, 20, 1e-3, 1, partial));
  EXPECT_EQ(partial[0], 7.0 * Eigen::Matrix3d::Identity());
  for (std::size_t i = 1; i < pts.size(); ++i) {
    if (pts[i].allFinite()) {
      ASSERT_EQ(partial[i], full[i]) << i;
    }
  }
  EXPECT_FALSE(computeMissingCovariances(tree, pts, all, 2, 1e-3, 1, partial));
}

} // namespace test_cell_neighbourhoods
