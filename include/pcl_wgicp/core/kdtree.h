/**
 * A compact 3D kd-tree for the hot loops of the registration: k-nearest
 * neighbours for covariances and a radius-bounded 1-NN for correspondences.
 *
 * Built on nanoflann (header-only, Debian's libnanoflann-dev). Measured on this
 * project's data (bench/bench_nearest_neighbour.cpp), one 1-NN query costs
 * about 0.2 us against about 3.5 us through pcl::search::KdTree, whose
 * per-query allocations and FLANN wrapping dominate GICP's run time.
 *
 * The tree keeps its own float copy of the finite points only; results are
 * reported as indices into the caller's original point array.
 *
 * The searches are compiled once, alone, in src/core/kdtree.cpp (see ARCHITECTURE.md,
 * "Unity build"): no includer instantiates nanoflann, and a large translation unit's
 * inlining limits cannot change how the hot loops are compiled.
 */
#pragma once

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <cstddef>
#include <memory>
#include <vector>

namespace pcl_wgicp
{
namespace core
{

class KdTree
{
public:
  using Points
      = std::vector<Eigen::Vector3f, Eigen::aligned_allocator<Eigen::Vector3f>>;

  KdTree();
  ~KdTree();
  KdTree(const KdTree&) = delete;
  KdTree& operator=(const KdTree&) = delete;

  /** \brief Build over points; non-finite points are skipped (never returned).
   * \param[in] points the points, indexed 0..n-1
   * \param[in] leaf_size maximum points per leaf (default 16, the fastest for both
   *            query kinds in bench/bench_nearest_neighbour.cpp)
   */
  void build(const Points& points, int leaf_size = 16);

  /** \brief The original index of the tree's j-th point, j < size(). The tree stores
   * its points leaf by leaf, so j = 0, 1, ... walks the cloud in a spatially coherent
   * order: queries made in that order find their tree nodes in cache. */
  int originalIndex(std::size_t j) const
  {
    return original_[j];
  }

  /** \brief Number of (finite) points in the tree. */
  std::size_t size() const
  {
    return points_.size();
  }

  /** \brief k nearest neighbours of q, sorted by distance.
   * \param[out] indices original indices (at least k entries of storage)
   * \param[out] sq_dists squared distances in m^2 (at least k entries)
   * \return the number found, min(k, size())
   */
  int knn(const Eigen::Vector3f& q, int k, int* indices, float* sq_dists) const;

  /** \brief The nearest neighbour of q strictly closer than sqrt(max_sq_dist).
   * \return false when there is none
   */
  bool nearest(const Eigen::Vector3f& q,
               float max_sq_dist,
               int& index,
               float& sq_dist) const;

private:
  struct Index; // nanoflann's index over points_ (src/core/kdtree.cpp)

  Points points_;
  std::vector<int> original_;
  std::unique_ptr<Index> index_;
};

} // namespace core
} // namespace pcl_wgicp
