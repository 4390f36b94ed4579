#include <pcl_wgicp/sim/ray_caster.h>

#include <pcl_wgicp/common/parallel.h>
#include <pcl_wgicp/common/threads.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pcl_wgicp
{
namespace sim
{

namespace
{
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kAzimuthBins = 720; // broad phase: 0.5° buckets
} // namespace

RayCaster::RayCaster(const StreetScene& scene, const LidarModel& lidar)
    : scene_(scene), lidar_(lidar), elevations_(lidar.beamElevations())
{
}

double
RayCaster::castRay(const Eigen::Vector3d& origin,
                   const Eigen::Vector3d& direction,
                   double time,
                   bool* dynamic) const
{
  const GroundPlane& ground = scene_.ground();
  const Eigen::Vector3d d = direction.normalized();
  Hit hit;
  const double dn = ground.normal.dot(d);
  if (std::abs(dn) > 1e-12) {
    const double t = (ground.offset - ground.normal.dot(origin)) / dn;
    if (t > 1e-9)
      hit.t = t;
  }
  std::vector<Primitive> all = scene_.statics();
  const std::vector<Primitive> moving = scene_.placeMovers(time);
  all.insert(all.end(), moving.begin(), moving.end());
  for (const Primitive& p : all) {
    if (p.kind == Primitive::BOX)
      intersectBox(p, origin, d, hit);
    else if (p.kind == Primitive::CYLINDER)
      intersectCylinder(p, origin, d, hit);
  }
  if (dynamic)
    *dynamic = hit.dynamic;
  return hit.t;
}

SimulatedFrame
RayCaster::scan(const Eigen::Matrix4d& pose,
                double time,
                std::uint64_t seed,
                std::size_t frame) const
{
  const LidarModel& lidar = lidar_;
  const GroundPlane& ground = scene_.ground();
  const Eigen::Matrix3d R = pose.topLeftCorner<3, 3>();
  const Eigen::Vector3d o = pose.topRightCorner<3, 1>();
  const Eigen::Matrix3d Rt = R.transpose();

  // Broad phase: primitives within range, moved into the sensor frame, bucketed by
  // azimuth.
  std::vector<Primitive> candidates;
  const double reach = lidar.max_range + scene_.maxStaticRadius();
  scene_.appendStaticsNear(o.x(), o.y(), reach, candidates);
  for (const Primitive& p : scene_.placeMovers(time))
    candidates.push_back(p);
  std::vector<Primitive> local;
  std::vector<std::vector<std::uint32_t>> bins(kAzimuthBins);
  const double bin_width = 2.0 * M_PI / kAzimuthBins;
  for (const Primitive& p : candidates) {
    Primitive q = p;
    q.center = Rt * (p.center - o);
    q.rotation = Rt * p.rotation;
    if (q.center.norm() - q.radius > lidar.max_range)
      continue;
    const std::uint32_t index = static_cast<std::uint32_t>(local.size());
    local.push_back(q);
    const double h = q.center.head<2>().norm();
    if (h <= q.radius + 1e-6) {
      for (auto& bin : bins)
        bin.push_back(index);
      continue;
    }
    const double az = std::atan2(q.center.y(), q.center.x());
    const double half = std::asin(std::min(1.0, q.radius / h));
    const long b0 = static_cast<long>(std::floor((az - half + M_PI) / bin_width));
    const long b1 = static_cast<long>(std::floor((az + half + M_PI) / bin_width));
    for (long b = b0; b <= b1; ++b)
      bins[static_cast<std::size_t>(((b % kAzimuthBins) + kAzimuthBins) % kAzimuthBins)]
          .push_back(index);
  }
  const Eigen::Vector3d ground_n = Rt * ground.normal;
  const double ground_c = ground.offset - ground.normal.dot(o);

  const int num_beams = static_cast<int>(elevations_.size());
  const int num_columns = lidar.numColumns();
  const double azimuth_step = 2.0 * M_PI / num_columns;
  std::vector<std::vector<pcl::PointXYZI>> beam_points(num_beams);
  std::vector<std::vector<std::uint8_t>> beam_labels(num_beams);
  const std::uint64_t frame_key = mix(mix(seed) ^ (0xF00Dull + frame));

  // Beams in parallel; every ray draws its own random numbers, so the scan does not
  // depend on the thread count.
  common::parallelFor(num_beams, common::resolveThreadCount(0), [&](int beam) {
    const double el = elevations_[beam];
    const double ce = std::cos(el), se = std::sin(el);
    for (int col = 0; col < num_columns; ++col) {
      // Velodyne order: starting behind the car, turning clockwise seen from above.
      double az = M_PI - (col + 0.5) * azimuth_step;
      const Eigen::Vector3d d(ce * std::cos(az), ce * std::sin(az), se);
      const RayRandom random{ mix(frame_key
                                  ^ mix((static_cast<std::uint64_t>(beam) << 32)
                                        | static_cast<std::uint64_t>(col))) };
      Hit hit;
      const double dn = ground_n.dot(d);
      if (dn < -1e-12) {
        hit.t = ground_c / dn;
        hit.cos_incidence = -dn;
        hit.albedo = 0.18f;
        if (hit.t <= 0.0)
          hit.t = kInf;
      }
      const long bin = static_cast<long>(std::floor((az + M_PI) / bin_width));
      for (const std::uint32_t index : bins[static_cast<std::size_t>(
               std::min<long>(std::max<long>(bin, 0), kAzimuthBins - 1))]) {
        const Primitive& p = local[index];
        if (p.kind == Primitive::BOX)
          intersectBox(p, Eigen::Vector3d::Zero(), d, hit);
        else if (p.kind == Primitive::CYLINDER)
          intersectCylinder(p, Eigen::Vector3d::Zero(), d, hit);
        else
          intersectCanopy(p, Eigen::Vector3d::Zero(), d, random, hit);
      }
      if (!(hit.t < lidar.max_range) || hit.t < lidar.min_range)
        continue;
      if (lidar.dropout_probability > 0.0) {
        const double grazing = 0.3 * std::max(0.0, 1.0 - hit.cos_incidence / 0.1);
        if (random.uniform(1) < lidar.dropout_probability + grazing)
          continue;
      }
      const double range = hit.t + lidar.range_noise_stddev * random.gaussian(2);
      if (range < lidar.min_range || range >= lidar.max_range)
        continue;
      pcl::PointXYZI p;
      p.x = static_cast<float>(range * d.x());
      p.y = static_cast<float>(range * d.y());
      p.z = static_cast<float>(range * d.z());
      const double intensity
          = hit.albedo * (0.25 + 0.75 * hit.cos_incidence) + 0.03 * random.gaussian(4);
      p.intensity = static_cast<float>(std::min(1.0, std::max(0.0, intensity)));
      beam_points[beam].push_back(p);
      beam_labels[beam].push_back(hit.dynamic ? 1 : 0);
    }
  });

  SimulatedFrame out;
  out.cloud.reset(new pcl::PointCloud<pcl::PointXYZI>);
  for (int beam = 0; beam < num_beams; ++beam) {
    out.cloud->insert(
        out.cloud->end(), beam_points[beam].begin(), beam_points[beam].end());
    out.labels.insert(
        out.labels.end(), beam_labels[beam].begin(), beam_labels[beam].end());
  }
  out.cloud->width = static_cast<std::uint32_t>(out.cloud->size());
  out.cloud->height = 1;
  out.cloud->is_dense = true;
  out.cloud->header.seq = static_cast<std::uint32_t>(frame);
  out.cloud->header.frame_id = "velodyne";
  return out;
}

} // namespace sim
} // namespace pcl_wgicp
