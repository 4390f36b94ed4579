// GICP covariances: the closed-form 3x3 eigen-decomposition and the parallel
// per-point estimate (core/covariance.h).
#include <pcl_wgicp/core/covariance.h>

#include <pcl_wgicp/common/parallel.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <limits>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

NeighbourhoodEigen
decomposeCovariance(const Eigen::Matrix3d& covariance)
{
  NeighbourhoodEigen out;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(covariance);
  out.eigenvalues = solver.eigenvalues().cwiseMax(0.0);
  out.normal = solver.eigenvectors().col(0);
  if (!out.normal.allFinite() || out.normal.squaredNorm() < 0.5)
    out.normal
        = Eigen::Vector3d::UnitZ(); // degenerate neighbourhood (coincident points)
  return out;
}

namespace
{

/** Covariances (and eigen-decompositions) of the points order[begin, end). */
void
covariancesOfRange(const KdTree& tree,
                   const KdTree::Points& points,
                   const std::vector<int>& order,
                   int k,
                   double epsilon,
                   int begin,
                   int end,
                   Matrix3dVector& covariances,
                   std::vector<NeighbourhoodEigen>* eigen)
{
  // One pair of neighbour buffers per thread, kept between calls.
  thread_local std::vector<int> idx;
  thread_local std::vector<float> d2;
  idx.resize(k);
  d2.resize(k);
  for (int j = begin; j < end; ++j) {
    const int i = order[j];
    if (!points[i].allFinite())
      continue;
    const int found = tree.knn(points[i], k, idx.data(), d2.data());
    const NeighbourhoodEigen e
        = decomposeCovariance(sampleCovariance(points, idx.data(), found));
    covariances[i] = regularizedCovariance(e.normal, epsilon);
    if (eigen)
      (*eigen)[i] = e;
  }
}

/** The order to query the points in: the tree's leaf order (consecutive queries
 * share tree nodes and neighbours in cache) when it visits every finite point once,
 * else 0, 1, ..., n - 1; only the points with wanted[i] != 0 (all when `wanted` is
 * null). Each point's result does not depend on the order. */
std::vector<int>
queryOrder(const KdTree& tree,
           const KdTree::Points& points,
           const std::vector<char>* wanted = nullptr)
{
  const std::size_t n = points.size();
  std::vector<int> order;
  std::vector<char> seen(n, 0);
  std::size_t finite = 0;
  for (const auto& p : points)
    finite += p.allFinite() ? 1 : 0;
  bool ok = tree.size() == finite;
  order.reserve(n);
  for (std::size_t j = 0; ok && j < tree.size(); ++j) {
    const int i = tree.originalIndex(j);
    ok = i >= 0 && static_cast<std::size_t>(i) < n && !seen[i] && points[i].allFinite();
    if (ok) {
      seen[i] = 1;
      if (!wanted || (*wanted)[i])
        order.push_back(i);
    }
  }
  if (!ok) {
    order.clear();
    for (std::size_t i = 0; i < n; ++i)
      if (!wanted || (*wanted)[i])
        order.push_back(static_cast<int>(i));
  }
  return order;
}

/** The covariances of the points `order`, in parallel blocks. */
void
covariancesInOrder(const KdTree& tree,
                   const KdTree::Points& points,
                   const std::vector<int>& order,
                   int k,
                   double epsilon,
                   int threads,
                   Matrix3dVector& covariances,
                   std::vector<NeighbourhoodEigen>* eigen)
{
  const int m = static_cast<int>(order.size());
  const int block = 128;
  common::parallelFor((m + block - 1) / block, threads, [&](int b) {
    covariancesOfRange(tree,
                       points,
                       order,
                       k,
                       epsilon,
                       b * block,
                       std::min(m, (b + 1) * block),
                       covariances,
                       eigen);
  });
}

} // namespace

bool
computeCovariances(const KdTree& tree,
                   const KdTree::Points& points,
                   int k,
                   double epsilon,
                   int threads,
                   Matrix3dVector& covariances,
                   std::vector<NeighbourhoodEigen>* eigen)
{
  if (k < 3 || static_cast<std::size_t>(k) > tree.size())
    return false;
  covariances.assign(points.size(), Eigen::Matrix3d::Identity());
  if (eigen)
    eigen->assign(points.size(), NeighbourhoodEigen());
  covariancesInOrder(
      tree, points, queryOrder(tree, points), k, epsilon, threads, covariances, eigen);
  return true;
}

Eigen::Matrix3d
uncomputedCovariance()
{
  return Eigen::Matrix3d::Constant(std::numeric_limits<double>::quiet_NaN());
}

bool
computeMissingCovariances(const KdTree& tree,
                          const KdTree::Points& points,
                          const std::vector<int>& indices,
                          int k,
                          double epsilon,
                          int threads,
                          Matrix3dVector& covariances)
{
  if (k < 3 || static_cast<std::size_t>(k) > tree.size())
    return false;
  std::vector<char> wanted(points.size(), 0);
  std::size_t count = 0;
  for (const int i : indices)
    if (points[i].allFinite() && !covariances[i].allFinite() && !wanted[i]) {
      wanted[i] = 1;
      ++count;
    }
  if (count == 0)
    return true;
  covariancesInOrder(tree,
                     points,
                     queryOrder(tree, points, &wanted),
                     k,
                     epsilon,
                     threads,
                     covariances,
                     nullptr);
  return true;
}

} // namespace core
} // namespace pcl_wgicp
