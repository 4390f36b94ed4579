// The kd-tree's searches on nanoflann (core/kdtree.h). Compiled alone, never in a unity
// batch (CMakeLists.txt): in a small translation unit GCC inlines nanoflann's result
// sets into its recursive search as it should.
#include <pcl_wgicp/core/kdtree.h>

#include <nanoflann.hpp>

#include <limits>

namespace pcl_wgicp
{
namespace core
{

namespace
{

constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();

/** nanoflann result set for one neighbour within a radius: pruning starts at the
 * radius, so far-away queries terminate early. */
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

/** nanoflann's view of the tree's points. */
struct Adaptor {
  const KdTree::Points* points;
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

using Nanoflann = nanoflann::KDTreeSingleIndexAdaptor<
    nanoflann::L2_Simple_Adaptor<float, Adaptor, float, std::size_t>,
    Adaptor,
    3,
    std::size_t>;

} // namespace

struct KdTree::Index {
  Index(const Points& points, int leaf_size)
      : adaptor{ &points },
        tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(leaf_size))
  {
  }
  Adaptor adaptor;
  Nanoflann tree;
};

KdTree::KdTree() = default;
KdTree::~KdTree() = default;

void
KdTree::build(const Points& points, int leaf_size)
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
  if (points_.empty())
    return;
  index_ = std::make_unique<Index>(points_, leaf_size);
  index_->tree.buildIndex();
  // Permute the stored points into the order of the tree's leaves, so that a leaf's
  // points are contiguous in memory (nanoflann visits them through vAcc, which then
  // becomes the identity). Neighbours and their order do not change.
  auto& order = index_->tree.vAcc;
  Points leaf_points(points_.size());
  std::vector<int> leaf_original(original_.size());
  for (std::size_t j = 0; j < order.size(); ++j) {
    leaf_points[j] = points_[order[j]];
    leaf_original[j] = original_[order[j]];
    order[j] = j;
  }
  points_.swap(leaf_points);
  original_.swap(leaf_original);
}

int
KdTree::knn(const Eigen::Vector3f& q, int k, int* indices, float* sq_dists) const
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
  index_->tree.findNeighbors(result, q.data(), nanoflann::SearchParams(32, 0.0f, true));
  const int n = static_cast<int>(result.size());
  for (int i = 0; i < n; ++i)
    indices[i] = original_[idx[i]];
  return n;
}

bool
KdTree::nearest(const Eigen::Vector3f& q,
                float max_sq_dist,
                int& index,
                float& sq_dist) const
{
  if (!index_)
    return false;
  NearestWithin result(max_sq_dist);
  index_->tree.findNeighbors(
      result, q.data(), nanoflann::SearchParams(32, 0.0f, false));
  if (result.index == kNone)
    return false;
  index = original_[result.index];
  sq_dist = result.dist;
  return true;
}

} // namespace core
} // namespace pcl_wgicp
