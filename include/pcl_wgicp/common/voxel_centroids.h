/**
 * Voxel centroids that carry a weight: points added one by one (from several clouds and
 * poses), one centroid per occupied cube of side `leaf`, with the mean intensity and
 * the mean weight of the points in it. The local map of the scan-to-map odometry and
 * the mapper's global map are built with it (pcl::VoxelGrid would need a point type
 * with a weight field for the weights, and the whole cloud at once).
 */
#pragma once

#include <Eigen/Core>

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <unordered_map>
#include <vector>

namespace pcl_wgicp
{
namespace common
{

/** \brief Accumulates points into voxels; see the file comment. */
class VoxelCentroids
{
public:
  /** \brief One centroid. */
  struct Centroid {
    Eigen::Vector3d position;
    float intensity;
    float weight;
  };

  /** \throws std::invalid_argument unless leaf > 0 */
  explicit VoxelCentroids(double leaf) : inverse_leaf_(1.0 / leaf)
  {
    if (!(leaf > 0.0) || !std::isfinite(leaf))
      throw std::invalid_argument("VoxelCentroids: the leaf size must be > 0");
  }

  /** \brief Add a point (non-finite points are skipped). Cells are 21 bits per axis:
   * ±2^20 voxels from the origin (524 km at 0.5 m); points beyond wrap around. */
  void add(const Eigen::Vector3d& p, float intensity = 0.0f, float weight = 1.0f)
  {
    if (!p.allFinite())
      return;
    Sum& s = voxels_[key(p)];
    s.position += p;
    s.intensity += intensity;
    s.weight += weight;
    ++s.count;
  }

  /** \brief Occupied voxels. */
  std::size_t size() const
  {
    return voxels_.size();
  }

  /** \brief The centroids (in no particular order, the same for the same input). */
  std::vector<Centroid> centroids() const
  {
    std::vector<Centroid> out;
    out.reserve(voxels_.size());
    for (const auto& v : voxels_) {
      const Sum& s = v.second;
      const double n = static_cast<double>(s.count);
      out.push_back({ s.position / n,
                      static_cast<float>(s.intensity / n),
                      static_cast<float>(s.weight / n) });
    }
    return out;
  }

private:
  struct Sum {
    Eigen::Vector3d position = Eigen::Vector3d::Zero();
    double intensity = 0.0;
    double weight = 0.0;
    std::size_t count = 0;
  };

  std::uint64_t key(const Eigen::Vector3d& p) const
  {
    const auto cell = [this](double v) {
      return static_cast<std::uint64_t>(
                 static_cast<std::int64_t>(std::floor(v * inverse_leaf_))
                 + (std::int64_t(1) << 20))
             & ((std::uint64_t(1) << 21) - 1);
    };
    return cell(p.x()) | (cell(p.y()) << 21) | (cell(p.z()) << 42);
  }

  double inverse_leaf_;
  std::unordered_map<std::uint64_t, Sum> voxels_;
};

} // namespace common
} // namespace pcl_wgicp
