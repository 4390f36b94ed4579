// Scan Context place descriptor and keyframe database (mapping/scan_context.h).
#include <pcl_wgicp/mapping/scan_context.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace pcl_wgicp
{
namespace mapping
{

namespace
{

constexpr double kTwoPi = 6.283185307179586476925;

void
checkParameters(const ScanContextParameters& p)
{
  if (p.rings < 1 || p.sectors < 1)
    throw std::invalid_argument(
        "pcl_wgicp::mapping::ScanContext: rings and sectors must be >= 1 (got "
        + std::to_string(p.rings) + " x " + std::to_string(p.sectors) + ")");
  if (!std::isfinite(p.max_radius) || p.max_radius <= 0.0)
    throw std::invalid_argument(
        "pcl_wgicp::mapping::ScanContext: max_radius must be finite and > 0");
  if (!std::isfinite(p.height_offset))
    throw std::invalid_argument(
        "pcl_wgicp::mapping::ScanContext: height_offset must be finite");
}

/** Azimuth of (x, y) in [0, 2 pi). */
double
azimuth(double x, double y)
{
  const double a = std::atan2(y, x);
  return a < 0.0 ? a + kTwoPi : a;
}

} // namespace

ScanContext::ScanContext(const std::vector<Eigen::Vector3f>& points,
                         const ScanContextParameters& p)
{
  checkParameters(p);
  matrix_ = Eigen::MatrixXf::Zero(p.rings, p.sectors);
  const double ring_width = p.max_radius / p.rings;
  const double sector_width = kTwoPi / p.sectors;
  for (const Eigen::Vector3f& point : points) {
    if (!point.allFinite())
      continue;
    const double x = point.x(), y = point.y();
    const double range = std::sqrt(x * x + y * y);
    if (range > p.max_radius)
      continue;
    // Clamps: range == max_radius and azimuths that round up to 2 pi.
    const int ring = std::min(p.rings - 1, static_cast<int>(range / ring_width));
    const int sector
        = std::min(p.sectors - 1, static_cast<int>(azimuth(x, y) / sector_width));
    const float height = static_cast<float>(point.z() + p.height_offset);
    float& bin = matrix_(ring, sector);
    bin = std::max(bin, height); // bins start at 0, so this is max(z + offset, 0)
  }
  ring_key_ = (matrix_.array() > 0.0f).cast<float>().rowwise().mean();
  column_norms_ = matrix_.colwise().norm().transpose();
}

bool
ScanContext::empty() const
{
  return matrix_.size() == 0 || !(matrix_.array() > 0.0f).any();
}

ScanContext::Match
ScanContext::compare(const ScanContext& other) const
{
  Match best;
  if (empty() || other.empty())
    return best;
  if (matrix_.rows() != other.matrix_.rows() || matrix_.cols() != other.matrix_.cols())
    throw std::invalid_argument("pcl_wgicp::mapping::ScanContext::compare: the "
                                "descriptors have different sizes");

  const int n = static_cast<int>(matrix_.cols());
  // cosine(j, l) between column j here and column l there, for all pairs at once.
  const Eigen::MatrixXd dots
      = (matrix_.transpose() * other.matrix_).cast<double>(); // n x n, small
  for (int shift = 0; shift < n; ++shift) {
    double sum = 0.0;
    int pairs = 0;
    for (int j = 0; j < n; ++j) {
      const int l = (j + shift) % n;
      const double norms = static_cast<double>(column_norms_[j])
                           * static_cast<double>(other.column_norms_[l]);
      if (norms <= 0.0)
        continue; // the paper skips pairs with an empty column
      sum += 1.0 - dots(j, l) / norms;
      ++pairs;
    }
    if (pairs == 0)
      continue;
    // Round-off can push a cosine a hair above 1.
    const double distance = std::min(1.0, std::max(0.0, sum / pairs));
    if (distance < best.distance) { // ties keep the smaller shift
      best.distance = distance;
      best.shift = shift;
    }
  }
  // Column j here holds azimuth ~ j * width of this frame; it matches column
  // j + shift there, azimuth ~ (j + shift) * width of the other frame. So a direction
  // at azimuth a here is at a + shift * width there: p_other = R_z(yaw) p_this.
  const int signed_shift = 2 * best.shift <= n ? best.shift : best.shift - n;
  best.yaw = signed_shift * (kTwoPi / n);
  return best;
}

ScanContextDatabase::ScanContextDatabase(const ScanContextParameters& parameters)
    : parameters_(parameters)
{
  checkParameters(parameters_);
}

void
ScanContextDatabase::add(std::size_t id, ScanContext descriptor)
{
  if (!entries_.empty() && id <= entries_.back().id)
    throw std::invalid_argument(
        "pcl_wgicp::mapping::ScanContextDatabase::add: ids must increase (got "
        + std::to_string(id) + " after " + std::to_string(entries_.back().id) + ")");
  if (!descriptor.empty()
      && (descriptor.matrix().rows() != parameters_.rings
          || descriptor.matrix().cols() != parameters_.sectors))
    throw std::invalid_argument("pcl_wgicp::mapping::ScanContextDatabase::add: the "
                                "descriptor's size does not match the parameters");
  entries_.push_back({ id, std::move(descriptor) });
}

std::vector<ScanContextDatabase::Candidate>
ScanContextDatabase::query(const ScanContext& descriptor,
                           std::size_t max_id,
                           double max_distance,
                           std::size_t count,
                           std::size_t preselect) const
{
  std::vector<Candidate> out;
  if (descriptor.empty() || count == 0)
    return out;
  if (descriptor.matrix().rows() != parameters_.rings
      || descriptor.matrix().cols() != parameters_.sectors)
    throw std::invalid_argument("pcl_wgicp::mapping::ScanContextDatabase::query: the "
                                "descriptor's size does not match the parameters");

  // Ids increase, so the eligible entries are a prefix.
  const auto end = std::lower_bound(
      entries_.begin(), entries_.end(), max_id, [](const Entry& e, std::size_t id) {
        return e.id < id;
      });
  std::vector<std::pair<float, std::size_t>> by_key; // (ring-key distance^2, index)
  for (auto it = entries_.begin(); it != end; ++it)
    if (!it->descriptor.empty())
      by_key.emplace_back(
          (it->descriptor.ringKey() - descriptor.ringKey()).squaredNorm(),
          static_cast<std::size_t>(it - entries_.begin()));

  const std::size_t keep = std::min(by_key.size(), std::max(preselect, count));
  std::partial_sort(by_key.begin(), by_key.begin() + keep, by_key.end());

  for (std::size_t k = 0; k < keep; ++k) {
    const Entry& e = entries_[by_key[k].second];
    const ScanContext::Match m = descriptor.compare(e.descriptor);
    if (m.distance <= max_distance)
      out.push_back({ e.id, m });
  }
  std::sort(out.begin(), out.end(), [](const Candidate& a, const Candidate& b) {
    return a.match.distance < b.match.distance
           || (a.match.distance == b.match.distance && a.id < b.id);
  });
  if (out.size() > count)
    out.resize(count);
  return out;
}

} // namespace mapping
} // namespace pcl_wgicp
