// GICP covariances: the closed-form 3x3 eigen-decomposition and the parallel
// per-point estimate (core/covariance.h).
#include <pcl_wgicp/core/covariance.h>

#include <pcl_wgicp/common/parallel.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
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

/** Covariances (and eigen-decompositions) of the points [begin, end). */
void
covariancesOfRange(const KdTree& tree,
                   const KdTree::Points& points,
                   int k,
                   double epsilon,
                   int begin,
                   int end,
                   Matrix3dVector& covariances,
                   std::vector<NeighbourhoodEigen>* eigen)
{
  std::vector<int> idx(k);
  std::vector<float> d2(k);
  for (int i = begin; i < end; ++i) {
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
  const int n = static_cast<int>(points.size());
  covariances.assign(points.size(), Eigen::Matrix3d::Identity());
  if (eigen)
    eigen->assign(points.size(), NeighbourhoodEigen());
  const int block = 128;
  common::parallelFor((n + block - 1) / block, threads, [&](int b) {
    covariancesOfRange(tree,
                       points,
                       k,
                       epsilon,
                       b * block,
                       std::min(n, (b + 1) * block),
                       covariances,
                       eigen);
  });
  return true;
}

} // namespace core
} // namespace pcl_wgicp
