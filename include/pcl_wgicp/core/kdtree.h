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
 */
#pragma once

#include <Eigen/Core>
#include <nanoflann.hpp>

#include <cmath>
#include <limits>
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

  KdTree() = default;
  KdTree(const KdTree&) = delete;
  KdTree& operator=(const KdTree&) = delete;

  /** \brief Build over points; non-finite points are skipped (never returned).
   * \param[in] points the points, indexed 0..n-1
   * \param[in] leaf_size maximum points per leaf (default 16, the fastest for both
   *            query kinds in bench/bench_nearest_neighbour.cpp)
   */
  void build(const Points& points, int leaf_size = 16)
  {
    points_.clear();
    original_.clear();
    points_.reserve(points.size());
    original_.reserve(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
      if (points[i].allFinite()) {
        points_.push_back(points[i]);
        original_.push_back(static_cast<int>(i));
      }
    }
    index_.reset();
    if (!points_.empty()) {
      index_ = std::make_unique<Index>(
          3, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(leaf_size));
      index_->buildIndex();
      storeInLeafOrder();
    }
  }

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
  int knn(const Eigen::Vector3f& q, int k, int* indices, float* sq_dists) const
  {
    if (!index_ || k <= 0)
      return 0;
    nanoflann::KNNResultSet<float, std::size_t, std::size_t> result(
        static_cast<std::size_t>(k));
    std::size_t local[64];
    std::vector<std::size_t> heap_local;
    std::size_t* idx = local;
    if (k > 64) {
      heap_local.resize(k);
      idx = heap_local.data();
    }
    result.init(idx, sq_dists);
    index_->findNeighbors(result, q.data(), nanoflann::SearchParams(32, 0.0f, true));
    const int n = static_cast<int>(result.size());
    for (int i = 0; i < n; ++i)
      indices[i] = original_[idx[i]];
    return n;
  }

  /** \brief The nearest neighbour of q strictly closer than sqrt(max_sq_dist).
   * \return false when there is none
   */
  bool
  nearest(const Eigen::Vector3f& q, float max_sq_dist, int& index, float& sq_dist) const
  {
    if (!index_)
      return false;
    NearestWithin result(max_sq_dist);
    index_->findNeighbors(result, q.data(), nanoflann::SearchParams(32, 0.0f, false));
    if (result.index == kNone)
      return false;
    index = original_[result.index];
    sq_dist = result.dist;
    return true;
  }

private:
  /** Permute the stored points into the order of the tree's leaves, so that a leaf's
   * points are contiguous in memory (nanoflann visits them through vAcc, which then
   * becomes the identity). Neighbours and their order do not change. */
  void storeInLeafOrder()
  {
    auto& order = index_->vAcc;
    Points points(points_.size());
    std::vector<int> original(original_.size());
    for (std::size_t j = 0; j < order.size(); ++j) {
      points[j] = points_[order[j]];
      original[j] = original_[order[j]];
      order[j] = j;
    }
    points_.swap(points);
    original_.swap(original);
  }

  static constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();

  /** nanoflann result set for one neighbour within a radius: pruning starts at
   * the radius, so far-away queries terminate early. */
  struct NearestWithin {
    explicit NearestWithin(float max_sq) : dist(max_sq) {}
    std::size_t size() const
    {
      return index == kNone ? 0 : 1;
    }
    bool full() const
    {
      return true;
    }
    bool addPoint(float d, std::size_t i)
    {
      if (d < dist) {
        dist = d;
        index = i;
      }
      return true;
    }
    float worstDist() const
    {
      return dist;
    }
    float dist;
    std::size_t index = kNone;
  };

  struct Adaptor {
    const Points* points;
    std::size_t kdtree_get_point_count() const
    {
      return points->size();
    }
    float kdtree_get_pt(std::size_t i, std::size_t dim) const
    {
      return (*points)[i][static_cast<int>(dim)];
    }
    template <class BBox> bool kdtree_get_bbox(BBox&) const
    {
      return false;
    }
  };

  using Index = nanoflann::KDTreeSingleIndexAdaptor<
      nanoflann::L2_Simple_Adaptor<float, Adaptor, float, std::size_t>,
      Adaptor,
      3,
      std::size_t>;

  Points points_;
  std::vector<int> original_;
  Adaptor adaptor_{ &points_ };
  std::unique_ptr<Index> index_;
};

} // namespace core
} // namespace pcl_wgicp
