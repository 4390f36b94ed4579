/**
 * GICP covariances and the geometric description of a neighbourhood.
 *
 * As in PCL's GeneralizedIterativeClosestPoint, the covariance of a point is
 * estimated from its k nearest neighbours (the point itself included) and then
 * regularised: its eigenvalues are replaced by (1, 1, epsilon), which models
 * the point as a sample of a plane. With n the eigenvector of the smallest
 * eigenvalue this is C = I - (1 - epsilon) n n^T, so one closed-form 3x3
 * eigen-decomposition per point is all that is needed.
 */
#pragma once

#include <pcl_wgicp/core/kdtree.h>
#include <pcl_wgicp/core/types.h>

#include <Eigen/Core>

#include <vector>

namespace pcl_wgicp
{
namespace core
{

/** \brief Eigen-decomposition of a neighbourhood's sample covariance. */
struct NeighbourhoodEigen {
  Eigen::Vector3d eigenvalues = Eigen::Vector3d::Zero(); ///< ascending, in m^2
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ(); ///< eigenvector of the smallest
};

/** \brief Closed-form eigen-decomposition of a symmetric 3x3 covariance. */
NeighbourhoodEigen decomposeCovariance(const Eigen::Matrix3d& covariance);

/** \brief GICP plane covariance U diag(1, 1, epsilon) U^T = I - (1 - epsilon) n n^T. */
inline Eigen::Matrix3d
regularizedCovariance(const Eigen::Vector3d& normal, double epsilon)
{
  return Eigen::Matrix3d::Identity() - (1.0 - epsilon) * normal * normal.transpose();
}

/** \brief Sample covariance (divided by the count, as PCL does) of selected points. */
template <typename PointArray>
inline Eigen::Matrix3d
sampleCovariance(const PointArray& points, const int* indices, int count)
{
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int j = 0; j < count; ++j)
    mean += points[indices[j]].template cast<double>();
  mean /= static_cast<double>(count);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int j = 0; j < count; ++j) {
    const Eigen::Vector3d d = points[indices[j]].template cast<double>() - mean;
    cov.noalias() += d * d.transpose();
  }
  return cov / static_cast<double>(count);
}

/** \brief Regularised GICP covariance of every point, in parallel.
 *
 * \param[in] tree kd-tree built over points
 * \param[in] points the cloud (non-finite points get an identity covariance and
 *            a default NeighbourhoodEigen; they are never used)
 * \param[in] k neighbourhood size, the point itself included (PCL default 20)
 * \param[in] epsilon the smallest regularised eigenvalue (PCL default 1e-3)
 * \param[in] threads threads (results do not depend on it)
 * \param[out] covariances one per point, indexed like points
 * \param[out] eigen optional: the raw neighbourhood eigen-decomposition per point
 * \return false if the tree holds fewer than k points
 */
bool computeCovariances(const KdTree& tree,
                        const KdTree::Points& points,
                        int k,
                        double epsilon,
                        int threads,
                        Matrix3dVector& covariances,
                        std::vector<NeighbourhoodEigen>* eigen = nullptr);

/** \brief A covariance entry that has not been computed yet (all NaN). */
Eigen::Matrix3d uncomputedCovariance();

/** \brief Regularised GICP covariances of the listed points that do not have one yet:
 * for each finite points[i], i in `indices`, whose covariances[i] is not finite, the
 * same k-neighbour covariance computeCovariances gives it (over the whole tree); the
 * other entries are left as they are. `covariances` has one entry per point. Lets a
 * registration pay only for the points that take part (docs/ARCHITECTURE.md §4,
 * rejection).
 * \return false (nothing computed) when k < 3 or the tree has fewer than k points
 */
bool computeMissingCovariances(const KdTree& tree,
                               const KdTree::Points& points,
                               const std::vector<int>& indices,
                               int k,
                               double epsilon,
                               int threads,
                               Matrix3dVector& covariances);

} // namespace core
} // namespace pcl_wgicp
