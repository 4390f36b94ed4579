#include <pcl_wgicp/sim/ray_caster.h>

#include <pcl_wgicp/common/parallel.h>
#include <pcl_wgicp/common/threads.h>
#include <pcl_wgicp/core/deskew.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace pcl_wgicp
{
namespace sim
{

namespace
{
constexpr int kAzimuthBins = 720; // broad phase: 0.5° buckets
// A moving object's shapes jump a little where its road frame turns at a vertex of the
// centre line (lateral offset times the turn); the per-column preselection of moving
// objects allows this much on top of their speed, metres.
constexpr double kMoverSlack = 1.0;

/** The sensor's timing: core::SweepModel's default (KITTI's HDL-64E) with the period.
 */
core::SweepModel
sweepModel(double period)
{
  core::SweepModel model;
  model.period = period > 0.0 ? period : 0.1; // the motion does not depend on it
  return model;
}

/** Whether the horizontal half-line from the origin at azimuth az (cos, sin) reaches
 * the disc of radius r around c's x, y: every ray of that column that can hit a sphere
 * (c, r) passes this. */
bool
columnReaches(const Eigen::Vector3d& c, double r, double cos_az, double sin_az)
{
  const double along = c.x() * cos_az + c.y() * sin_az;
  if (along >= 0.0)
    return std::abs(c.y() * cos_az - c.x() * sin_az) <= r;
  return c.head<2>().squaredNorm() <= r * r;
}

/** One column of a sweep: when it is taken and where the sensor is then. */
struct SweepColumn {
  double tau = 0.0;                                    ///< seconds from the reference
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();     ///< in the reference frame
  Eigen::Vector3d o = Eigen::Vector3d::Zero();         ///< in the reference frame
  Eigen::Matrix4d world = Eigen::Matrix4d::Identity(); ///< sensor pose in the world
  double ground_c = 0.0; ///< ground plane offset seen from o (reference frame)
};

} // namespace

Eigen::Matrix4d
SensorSweep::at(double tau) const
{
  return core::SweepMotion(
             tau < 0.0 ? before : after, frame_period, sweepModel(period), 1)
      .at(tau);
}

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
  auto test = [&](const Primitive& p) {
    if (p.kind == Primitive::BOX)
      intersectBox(p, origin, d, hit);
    else if (p.kind == Primitive::CYLINDER)
      intersectCylinder(p, origin, d, hit);
  };
  for (const Primitive& p : scene_.statics())
    test(p);
  for (const Primitive& p : scene_.placeMovers(time))
    test(p);
  if (dynamic)
    *dynamic = hit.dynamic;
  return hit.t;
}

SimulatedFrame
RayCaster::scan(const Eigen::Matrix4d& pose,
                double time,
                std::uint64_t seed,
                std::size_t frame,
                const SensorSweep& sweep) const
{
  const LidarModel& lidar = lidar_;
  const GroundPlane& ground = scene_.ground();
  const Eigen::Matrix3d R = pose.topLeftCorner<3, 3>();
  const Eigen::Vector3d o = pose.topRightCorner<3, 1>();
  const Eigen::Matrix3d Rt = R.transpose();
  const int num_columns = lidar.numColumns();
  const double azimuth_step = 2.0 * M_PI / num_columns;
  // Velodyne order: starting behind the car, turning clockwise seen from above.
  auto columnAzimuth = [&](int col) { return M_PI - (col + 0.5) * azimuth_step; };

  // A sweep: each column's time (core::sweepTime of its azimuth, so the simulator and
  // core::SweepMotion cannot disagree) and the sensor pose then, in the reference
  // sensor frame. shift and shift_h bound how far (in 3-D, horizontally) the sensor
  // gets from the reference origin.
  const bool sweeping = sweep.period > 0.0;
  std::vector<SweepColumn> columns;
  double shift = 0.0, shift_h = 0.0;
  if (sweeping) {
    const core::SweepModel model = sweepModel(sweep.period);
    const core::SweepMotion before(sweep.before, sweep.frame_period, model, 1),
        after(sweep.after, sweep.frame_period, model, 1);
    columns.resize(static_cast<std::size_t>(num_columns));
    for (int col = 0; col < num_columns; ++col) {
      SweepColumn& c = columns[col];
      const double az = columnAzimuth(col);
      c.tau = core::sweepTime(std::cos(az), std::sin(az), model);
      const Eigen::Matrix4d T = c.tau < 0.0 ? before.at(c.tau) : after.at(c.tau);
      c.R = T.topLeftCorner<3, 3>();
      c.o = T.topRightCorner<3, 1>();
      c.world = pose * T;
      shift = std::max(shift, c.o.norm());
      shift_h = std::max(shift_h, c.o.head<2>().norm());
    }
  }

  // Broad phase: primitives within range, moved into the (reference) sensor frame,
  // bucketed by azimuth. During a sweep a ray starts up to shift_h from the reference
  // origin; a ray from there that hits a sphere (c, r) has a parallel twin from the
  // origin that passes within r + shift_h of c, so widening every radius by shift_h
  // keeps each ray's bin complete (with bins taken at the ray's direction).
  std::vector<Primitive> candidates;
  const double reach = lidar.max_range + scene_.maxStaticRadius() + shift;
  scene_.appendStaticsNear(o.x(), o.y(), reach, candidates);
  if (!sweeping) // a sweep places the moving objects per column, below
    for (const Primitive& p : scene_.placeMovers(time))
      candidates.push_back(p);
  std::vector<Primitive> local;
  std::vector<std::vector<std::uint32_t>> bins(kAzimuthBins);
  const double bin_width = 2.0 * M_PI / kAzimuthBins;
  for (const Primitive& p : candidates) {
    Primitive q = p;
    q.center = Rt * (p.center - o);
    q.rotation = Rt * p.rotation;
    if (q.center.norm() - q.radius > lidar.max_range + shift)
      continue;
    const std::uint32_t index = static_cast<std::uint32_t>(local.size());
    local.push_back(q);
    const double h = q.center.head<2>().norm();
    const double radius = q.radius + shift_h;
    if (h <= radius + 1e-6) {
      for (auto& bin : bins)
        bin.push_back(index);
      continue;
    }
    const double az = std::atan2(q.center.y(), q.center.x());
    const double half = std::asin(std::min(1.0, radius / h));
    const long b0 = static_cast<long>(std::floor((az - half + M_PI) / bin_width));
    const long b1 = static_cast<long>(std::floor((az + half + M_PI) / bin_width));
    for (long b = b0; b <= b1; ++b)
      bins[static_cast<std::size_t>(((b % kAzimuthBins) + kAzimuthBins) % kAzimuthBins)]
          .push_back(index);
  }
  const Eigen::Vector3d ground_n = Rt * ground.normal;
  const double ground_c = ground.offset - ground.normal.dot(o);
  for (SweepColumn& c : columns)
    c.ground_c = ground_c - ground_n.dot(c.o);

  // A sweep's moving objects, placed exactly at each column's time and moved into that
  // column's sensor frame (its rays then start at the origin). Placing them once per
  // column, not per time slice, keeps the ground truth exact (a slice of 1/64 sweep
  // would leave a car 8 mm off at 10 m/s) and costs little: an object is placed only
  // for the columns that its reference-time bounding sphere, grown by its speed times
  // the time from the reference, can reach. Column col's shapes are
  // column_movers[column_begin[col], column_begin[col + 1]).
  std::vector<Primitive> column_movers;
  std::vector<std::size_t> column_begin(1, 0);
  if (sweeping) {
    struct Nearby {
      std::size_t k;
      double speed;
      std::vector<Primitive> shapes; // at the reference time, reference sensor frame
    };
    std::vector<Nearby> nearby;
    const double half_sweep = 0.5 * sweep.period;
    for (std::size_t k = 0; k < scene_.movers().size(); ++k) {
      Nearby n{ k, scene_.moverSpeedBound(k), {} };
      if (!scene_.placeMover(k, time, n.shapes))
        continue; // off the road now; within half a sweep it does not come into view
      bool near = false;
      for (Primitive& p : n.shapes) {
        p.center = Rt * (p.center - o);
        near = near
               || p.center.norm() - p.radius
                      <= lidar.max_range + shift + n.speed * half_sweep + kMoverSlack;
      }
      if (near)
        nearby.push_back(std::move(n));
    }
    std::vector<Primitive> placed;
    for (int col = 0; col < num_columns; ++col) {
      const SweepColumn& c = columns[col];
      const double az = columnAzimuth(col), ca = std::cos(az), sa = std::sin(az);
      const Eigen::Matrix3d Rct = c.R.transpose();
      const Eigen::Matrix3d Rwt = c.world.topLeftCorner<3, 3>().transpose();
      const Eigen::Vector3d ow = c.world.topRightCorner<3, 1>();
      for (const Nearby& n : nearby) {
        const double grow = n.speed * std::abs(c.tau) + kMoverSlack;
        bool reachable = false;
        for (const Primitive& p : n.shapes)
          reachable = reachable
                      || columnReaches(Rct * (p.center - c.o), p.radius + grow, ca, sa);
        if (!reachable)
          continue;
        placed.clear();
        scene_.placeMover(n.k, time + c.tau, placed);
        for (Primitive& p : placed) {
          p.center = Rwt * (p.center - ow);
          p.rotation = Rwt * p.rotation;
          if (p.center.norm() - p.radius <= lidar.max_range
              && columnReaches(p.center, p.radius, ca, sa))
            column_movers.push_back(p);
        }
      }
      column_begin.push_back(column_movers.size());
    }
  }

  const int num_beams = static_cast<int>(elevations_.size());
  std::vector<std::vector<pcl::PointXYZI>> beam_points(num_beams);
  std::vector<std::vector<std::uint8_t>> beam_labels(num_beams);
  std::vector<std::vector<float>> beam_times(num_beams);
  const std::uint64_t frame_key = mix(mix(seed) ^ (0xF00Dull + frame));

  // Beams in parallel; every ray draws its own random numbers, so the scan does not
  // depend on the thread count.
  common::parallelFor(num_beams, common::resolveThreadCount(0), [&](int beam) {
    // At most one point a column: one allocation per beam, not a dozen regrowths in
    // each thread's heap per frame (which fragmented memory over long runs).
    beam_points[beam].reserve(static_cast<std::size_t>(num_columns));
    beam_labels[beam].reserve(static_cast<std::size_t>(num_columns));
    beam_times[beam].reserve(static_cast<std::size_t>(num_columns));
    const double el = elevations_[beam];
    const double ce = std::cos(el), se = std::sin(el);
    for (int col = 0; col < num_columns; ++col) {
      double az = columnAzimuth(col);
      const Eigen::Vector3d d(ce * std::cos(az), ce * std::sin(az), se);
      const RayRandom random{ mix(frame_key
                                  ^ mix((static_cast<std::uint64_t>(beam) << 32)
                                        | static_cast<std::uint64_t>(col))) };
      // The ray in the reference sensor frame: from the origin along d, or during a
      // sweep from where the sensor is at the column's time.
      Eigen::Vector3d ray_o = Eigen::Vector3d::Zero(), ray_d = d;
      double ray_ground_c = ground_c, ray_az = az;
      if (sweeping) {
        const SweepColumn& c = columns[col];
        ray_o = c.o;
        ray_d = c.R * d;
        ray_ground_c = c.ground_c;
        ray_az = std::atan2(ray_d.y(), ray_d.x());
      }
      Hit hit;
      const double dn = ground_n.dot(ray_d);
      if (dn < -1e-12) {
        hit.t = ray_ground_c / dn;
        hit.cos_incidence = -dn;
        hit.albedo = 0.18f;
        if (hit.t <= 0.0)
          hit.t = kNoHit;
      }
      const long bin = static_cast<long>(std::floor((ray_az + M_PI) / bin_width));
      for (const std::uint32_t index : bins[static_cast<std::size_t>(
               std::min<long>(std::max<long>(bin, 0), kAzimuthBins - 1))]) {
        const Primitive& p = local[index];
        if (p.kind == Primitive::BOX)
          intersectBox(p, ray_o, ray_d, hit);
        else if (p.kind == Primitive::CYLINDER)
          intersectCylinder(p, ray_o, ray_d, hit);
        else
          intersectCanopy(p, ray_o, ray_d, random, hit);
      }
      if (sweeping) // the moving objects, in the column's own sensor frame
        for (std::size_t k = column_begin[col]; k < column_begin[col + 1]; ++k) {
          const Primitive& p = column_movers[k];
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
      // The point in the sensor frame of its own time, as a spinning lidar writes it.
      pcl::PointXYZI p;
      p.x = static_cast<float>(range * d.x());
      p.y = static_cast<float>(range * d.y());
      p.z = static_cast<float>(range * d.z());
      const double intensity
          = hit.albedo * (0.25 + 0.75 * hit.cos_incidence) + 0.03 * random.gaussian(4);
      p.intensity = static_cast<float>(std::min(1.0, std::max(0.0, intensity)));
      beam_points[beam].push_back(p);
      beam_labels[beam].push_back(hit.dynamic ? 1 : 0);
      beam_times[beam].push_back(sweeping ? static_cast<float>(columns[col].tau)
                                          : 0.0f);
    }
  });

  SimulatedFrame out;
  out.cloud.reset(new pcl::PointCloud<pcl::PointXYZI>);
  std::size_t total = 0;
  for (const auto& points : beam_points)
    total += points.size();
  out.cloud->reserve(total);
  out.labels.reserve(total);
  out.times.reserve(total);
  for (int beam = 0; beam < num_beams; ++beam) {
    out.cloud->insert(
        out.cloud->end(), beam_points[beam].begin(), beam_points[beam].end());
    out.labels.insert(
        out.labels.end(), beam_labels[beam].begin(), beam_labels[beam].end());
    out.times.insert(out.times.end(), beam_times[beam].begin(), beam_times[beam].end());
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
