/*
 * pcl_wgicp — the road of the simulated street: its centre line (a polyline with arc
 * length) and a lookup that keeps objects off the road.
 */
#pragma once

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <cstdint>
#include <unordered_map>
#include <vector>

namespace pcl_wgicp
{
namespace sim
{

/** \brief A polyline with arc length, for placing things along the road (world x, y,
 * metres). */
class CenterLine
{
public:
  /** \brief Take the points, dropping any closer than 0.5 m to the previous one. */
  void build(std::vector<Eigen::Vector2d> points);

  /** \brief Arc length of the first point (0). */
  double begin() const
  {
    return s_.front();
  }

  /** \brief Arc length of the last point. */
  double end() const
  {
    return s_.back();
  }

  /** \brief The points kept. */
  const std::vector<Eigen::Vector2d>& points() const
  {
    return points_;
  }

  /** \brief Position and unit tangent at arc length s (clamped to the line). */
  void at(double s, Eigen::Vector2d& position, Eigen::Vector2d& tangent) const;

  /** \brief Arc length of the point of the line nearest to q, looking only at the
   * segments that overlap the arc lengths [s_min, s_max] (a window keeps a path that
   * comes back to a place on its own part of the line). */
  double project(const Eigen::Vector2d& q, double s_min, double s_max) const;

private:
  std::vector<Eigen::Vector2d> points_;
  std::vector<double> s_;
};

/** \brief Samples of the centre line (1 m apart) in a hash grid, to keep objects off
 * the road everywhere. */
class RoadClearance
{
public:
  explicit RoadClearance(const CenterLine& line);

  /** \brief Smallest distance from the centre line to a rectangle (centre c, unit axis
   * e, half sizes ha along e and hb across), looking only within search metres of it
   * (+inf when no sample is that close). */
  double distanceToRectangle(const Eigen::Vector2d& c,
                             const Eigen::Vector2d& e,
                             double ha,
                             double hb,
                             double search) const;

private:
  static long cell(double v);
  static std::int64_t key(long x, long y);

  std::vector<Eigen::Vector2d> samples_;
  std::unordered_map<std::int64_t, std::vector<std::size_t>> grid_;
};

} // namespace sim
} // namespace pcl_wgicp
