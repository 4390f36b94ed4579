#include <pcl_wgicp/sim/road.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pcl_wgicp
{
namespace sim
{

void
CenterLine::build(std::vector<Eigen::Vector2d> points)
{
  points_.clear();
  for (const Eigen::Vector2d& q : points)
    if (points_.empty() || (q - points_.back()).norm() > 0.5)
      points_.push_back(q);
  s_.assign(points_.size(), 0.0);
  for (std::size_t i = 1; i < points_.size(); ++i)
    s_[i] = s_[i - 1] + (points_[i] - points_[i - 1]).norm();
}

void
CenterLine::at(double s, Eigen::Vector2d& position, Eigen::Vector2d& tangent) const
{
  s = std::min(std::max(s, s_.front()), s_.back());
  std::size_t k = static_cast<std::size_t>(std::upper_bound(s_.begin(), s_.end(), s)
                                           - s_.begin());
  k = std::min(std::max<std::size_t>(k, 1), points_.size() - 1);
  const double len = s_[k] - s_[k - 1];
  const double f = len > 0.0 ? (s - s_[k - 1]) / len : 0.0;
  position = points_[k - 1] + f * (points_[k] - points_[k - 1]);
  tangent = (points_[k] - points_[k - 1]).normalized();
}

double
CenterLine::project(const Eigen::Vector2d& q, double s_min, double s_max) const
{
  if (points_.size() < 2)
    return s_.front();
  double best = std::numeric_limits<double>::infinity();
  double best_s = std::min(std::max(s_min, s_.front()), s_.back());
  // First segment whose end reaches s_min, then on while its start is before s_max.
  std::size_t k = static_cast<std::size_t>(std::lower_bound(s_.begin(), s_.end(), s_min)
                                           - s_.begin());
  for (k = std::max<std::size_t>(k, 1); k < points_.size() && s_[k - 1] <= s_max; ++k) {
    const Eigen::Vector2d a = points_[k - 1], ab = points_[k] - a;
    const double len2 = ab.squaredNorm();
    const double f
        = len2 > 0.0 ? std::min(1.0, std::max(0.0, (q - a).dot(ab) / len2)) : 0.0;
    const double d = (a + f * ab - q).squaredNorm();
    if (d < best) {
      best = d;
      best_s = s_[k - 1] + f * (s_[k] - s_[k - 1]);
    }
  }
  return best_s;
}

RoadClearance::RoadClearance(const CenterLine& line)
{
  const double step = 1.0;
  for (double s = line.begin(); s <= line.end(); s += step) {
    Eigen::Vector2d q, t;
    line.at(s, q, t);
    samples_.push_back(q);
  }
  for (std::size_t i = 0; i < samples_.size(); ++i)
    grid_[key(cell(samples_[i].x()), cell(samples_[i].y()))].push_back(i);
}

double
RoadClearance::distanceToRectangle(const Eigen::Vector2d& c,
                                   const Eigen::Vector2d& e,
                                   double ha,
                                   double hb,
                                   double search) const
{
  const Eigen::Vector2d n(-e.y(), e.x());
  const double reach = std::hypot(ha, hb) + search;
  double best = std::numeric_limits<double>::infinity();
  for (long gx = cell(c.x() - reach); gx <= cell(c.x() + reach); ++gx)
    for (long gy = cell(c.y() - reach); gy <= cell(c.y() + reach); ++gy) {
      const auto it = grid_.find(key(gx, gy));
      if (it == grid_.end())
        continue;
      for (const std::size_t i : it->second) {
        const Eigen::Vector2d r = samples_[i] - c;
        const double da = std::max(std::abs(r.dot(e)) - ha, 0.0);
        const double db = std::max(std::abs(r.dot(n)) - hb, 0.0);
        best = std::min(best, std::hypot(da, db));
      }
    }
  return best;
}

long
RoadClearance::cell(double v)
{
  return static_cast<long>(std::floor(v / 8.0));
}

std::int64_t
RoadClearance::key(long x, long y)
{
  return (static_cast<std::int64_t>(x) << 32)
         ^ static_cast<std::int64_t>(y & 0xffffffffL);
}

} // namespace sim
} // namespace pcl_wgicp
