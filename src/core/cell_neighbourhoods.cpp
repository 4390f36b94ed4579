// The first-stage neighbourhoods: sample covariances over blocks of 3 x 3 x 3 grid
// cells (core/cell_neighbourhoods.h).
#include <pcl_wgicp/core/cell_neighbourhoods.h>

#include <pcl_wgicp/common/parallel.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

namespace pcl_wgicp
{
namespace core
{

namespace
{

/** Cell coordinates are biased into [kMargin, 2^21 - kMargin) and packed as
 * (x << 42) | (y << 21) | z, so the cells (x, y, z - 1 .. z + 1) are three
 * consecutive keys. Farther cells (over 1,000 km at 1 m) are clamped into the range. */
constexpr int kBits = 21;
constexpr std::int64_t kBias = std::int64_t(1) << (kBits - 1);
constexpr std::int64_t kMargin = 2;
constexpr std::int64_t kMaxCoordinate = (std::int64_t(1) << kBits) - kMargin;

std::uint64_t
packKey(std::int64_t x, std::int64_t y, std::int64_t z)
{
  return (static_cast<std::uint64_t>(x) << (2 * kBits))
         | (static_cast<std::uint64_t>(y) << kBits) | static_cast<std::uint64_t>(z);
}

std::int64_t
cellCoordinate(double value, double origin, double cell)
{
  const double c = std::floor((value - origin) / cell) + static_cast<double>(kBias);
  return static_cast<std::int64_t>(
      std::clamp(c, static_cast<double>(kMargin), static_cast<double>(kMaxCoordinate)));
}

/** The points of one cell: count, and the first two moments about the cell's own
 * corner (small numbers, so the block's covariance loses no precision). */
struct CellMoments {
  double count = 0.0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
};

} // namespace

void
computeCellNeighbourhoods(const KdTree::Points& points,
                          double cell,
                          int threads,
                          std::vector<NeighbourhoodEigen>& eigen,
                          std::vector<double>* plane_offsets)
{
  const std::size_t n = points.size();
  eigen.assign(n, NeighbourhoodEigen());
  if (plane_offsets)
    plane_offsets->assign(n, 0.0);
  if (!(cell > 0.0) || !std::isfinite(cell))
    return;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  for (const auto& p : points)
    if (p.allFinite()) {
      origin = p.cast<double>();
      break;
    }

  // Sort the finite points by cell.
  std::vector<std::pair<std::uint64_t, int>> keyed;
  keyed.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto& p = points[i];
    if (!p.allFinite())
      continue;
    keyed.emplace_back(packKey(cellCoordinate(p.x(), origin.x(), cell),
                               cellCoordinate(p.y(), origin.y(), cell),
                               cellCoordinate(p.z(), origin.z(), cell)),
                       static_cast<int>(i));
  }
  std::sort(keyed.begin(), keyed.end());

  // One entry per occupied cell.
  std::vector<std::uint64_t> keys;
  std::vector<CellMoments> moments;
  std::vector<int> first_point; // into keyed, one past the end at the back
  const std::uint64_t mask = (std::uint64_t(1) << kBits) - 1;
  const auto corner = [&](std::uint64_t key) {
    return Eigen::Vector3d(
        origin.x()
            + cell * static_cast<double>(std::int64_t(key >> (2 * kBits)) - kBias),
        origin.y()
            + cell * static_cast<double>(std::int64_t((key >> kBits) & mask) - kBias),
        origin.z() + cell * static_cast<double>(std::int64_t(key & mask) - kBias));
  };
  for (std::size_t j = 0; j < keyed.size(); ++j) {
    if (keys.empty() || keys.back() != keyed[j].first) {
      keys.push_back(keyed[j].first);
      moments.emplace_back();
      first_point.push_back(static_cast<int>(j));
    }
    const Eigen::Vector3d d
        = points[keyed[j].second].cast<double>() - corner(keys.back());
    CellMoments& m = moments.back();
    m.count += 1.0;
    m.sum += d;
    m.outer.noalias() += d * d.transpose();
  }
  first_point.push_back(static_cast<int>(keyed.size()));

  // Each cell's block: the moments of its 27 cells moved to its corner. Column (dx, dy)
  // of the block starts at key + offset (a constant per column), so over the cells in
  // key order each column's start only moves forward: one cursor per column, set by a
  // binary search at the start of a task and advanced from there.
  const int cells = static_cast<int>(keys.size());
  const int block = 256;
  common::parallelFor((cells + block - 1) / block, threads, [&](int b) {
    const int end = std::min(cells, (b + 1) * block);
    std::size_t cursor[9];
    for (int c = b * block; c < end; ++c) {
      const std::uint64_t key = keys[c];
      const std::int64_t x = std::int64_t(key >> (2 * kBits));
      const std::int64_t y = std::int64_t((key >> kBits) & mask);
      const std::int64_t z = std::int64_t(key & mask);
      double count = 0.0;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      Eigen::Matrix3d outer = Eigen::Matrix3d::Zero();
      int column = 0;
      for (std::int64_t dx = -1; dx <= 1; ++dx)
        for (std::int64_t dy = -1; dy <= 1; ++dy, ++column) {
          const std::uint64_t low = packKey(x + dx, y + dy, z - 1);
          std::size_t& at = cursor[column];
          if (c == b * block)
            at = static_cast<std::size_t>(
                std::lower_bound(keys.begin(), keys.end(), low) - keys.begin());
          else
            while (at < keys.size() && keys[at] < low)
              ++at;
          for (std::size_t it = at; it < keys.size() && keys[it] <= low + 2; ++it) {
            const CellMoments& m = moments[it];
            const Eigen::Vector3d shift
                = cell
                  * Eigen::Vector3d(
                      static_cast<double>(dx),
                      static_cast<double>(dy),
                      static_cast<double>(std::int64_t(keys[it] & mask) - z));
            // sum (d + s)(d + s)^T = outer + sum s^T + s sum^T + count s s^T
            count += m.count;
            sum += m.sum + m.count * shift;
            outer += m.outer + m.sum * shift.transpose() + shift * m.sum.transpose()
                     + m.count * shift * shift.transpose();
          }
        }
      const Eigen::Vector3d mean = sum / count;
      const Eigen::Matrix3d covariance = outer / count - mean * mean.transpose();
      const NeighbourhoodEigen e = decomposeCovariance(covariance);
      const Eigen::Vector3d centroid = corner(key) + mean;
      for (int j = first_point[c]; j < first_point[c + 1]; ++j) {
        const int i = keyed[j].second;
        eigen[i] = e;
        if (plane_offsets)
          (*plane_offsets)[i]
              = std::abs(e.normal.dot(points[i].cast<double>() - centroid));
      }
    }
  });
}

} // namespace core
} // namespace pcl_wgicp
