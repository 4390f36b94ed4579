#include <pcl_wgicp/sim/lidar_simulator.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <unordered_map>

namespace pcl_wgicp {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDeg = M_PI / 180.0;
constexpr int kAzimuthBins = 720;   // broad phase: 0.5° buckets
constexpr double kGridCell = 20.0;  // broad phase: metres per cell of the static object grid
constexpr double kExtension = 150.0;// road continues this far before the first and after the last frame

// ---- counter-based randomness (portable, order-independent) --------------------------------

std::uint64_t
mix(std::uint64_t z)
{
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double
toUniform(std::uint64_t z)
{
  return (static_cast<double>(z >> 11) + 0.5) * 0x1.0p-53; // (0, 1)
}

/** Sequential generator for the scene layout. */
class LayoutRandom {
public:
  explicit LayoutRandom(std::uint64_t seed) : state_(mix(seed ^ 0x5CE4Eull)) {}
  double
  uniform()
  {
    state_ = mix(state_);
    return toUniform(state_);
  }
  double
  uniform(double a, double b)
  {
    return a + (b - a) * uniform();
  }
  bool
  chance(double p)
  {
    return uniform() < p;
  }

private:
  std::uint64_t state_;
};

/** Random numbers for one ray: a hash of (seed, frame, beam, column, stream). */
struct RayRandom {
  std::uint64_t key;
  double
  uniform(std::uint64_t stream) const
  {
    return toUniform(mix(key ^ mix(stream + 0x1234567ull)));
  }
  double
  gaussian(std::uint64_t stream) const
  {
    const double u1 = uniform(2 * stream), u2 = uniform(2 * stream + 1);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }
};

// ---- primitives ----------------------------------------------------------------------------

struct Primitive {
  enum Kind : std::uint8_t { BOX, CYLINDER, CANOPY };
  Kind kind = BOX;
  bool dynamic = false;
  float albedo = 0.3f;
  float mean_free_path = 1.0f; // canopy only, metres
  std::uint32_t id = 0;        // stable identity, seeds canopy scattering
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity(); // columns: local axes (cylinder: z)
  Eigen::Vector3d half = Eigen::Vector3d::Ones(); // box half sizes; cylinder (r, r, h/2); radii
  double radius = 1.0;                            // bounding sphere

  void
  updateRadius()
  {
    radius = kind == CYLINDER ? std::hypot(half.x(), half.z()) : half.norm();
  }
};

struct Hit {
  double t = kInf;
  double cos_incidence = 1.0;
  float albedo = 0.0f;
  bool dynamic = false;
};

/** Ray–oriented box (slab test in the box frame). */
void
intersectBox(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d, Hit& hit)
{
  const Eigen::Vector3d lo = p.rotation.transpose() * (o - p.center);
  const Eigen::Vector3d ld = p.rotation.transpose() * d;
  double t_near = -kInf, t_far = kInf;
  int axis = -1;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(ld[k]) < 1e-12) {
      if (std::abs(lo[k]) > p.half[k])
        return;
      continue;
    }
    double t1 = (-p.half[k] - lo[k]) / ld[k];
    double t2 = (p.half[k] - lo[k]) / ld[k];
    if (t1 > t2)
      std::swap(t1, t2);
    if (t1 > t_near) {
      t_near = t1;
      axis = k;
    }
    t_far = std::min(t_far, t2);
    if (t_near > t_far)
      return;
  }
  if (axis < 0 || t_near <= 1e-9 || t_near >= hit.t) // behind, inside, or farther than a hit
    return;
  hit.t = t_near;
  hit.cos_incidence = std::abs(ld[axis]);
  hit.albedo = p.albedo;
  hit.dynamic = p.dynamic;
}

/** Ray–finite cylinder (side and both caps). */
void
intersectCylinder(const Primitive& p, const Eigen::Vector3d& o, const Eigen::Vector3d& d, Hit& hit)
{
  const Eigen::Vector3d a = p.rotation.col(2);
  const Eigen::Vector3d oc = o - p.center;
  const double oa = oc.dot(a), da = d.dot(a);
  const Eigen::Vector3d op = oc - oa * a, dp = d - da * a;
  const double r = p.half.x(), h = p.half.z();
  const double A = dp.squaredNorm(), B = 2.0 * op.dot(dp), C = op.squaredNorm() - r * r;
  double best = kInf, cos_inc = 1.0;
  if (A > 1e-12) {
    const double disc = B * B - 4.0 * A * C;
    if (disc >= 0.0) {
      const double t = (-B - std::sqrt(disc)) / (2.0 * A);
      const double z = oa + t * da;
      if (t > 1e-9 && std::abs(z) <= h) {
        best = t;
        cos_inc = std::abs((op + t * dp).dot(d)) / r;
      }
    }
  }
  if (std::abs(da) > 1e-12) {
    for (const double cap : {-h, h}) {
      const double t = (cap - oa) / da;
      if (t > 1e-9 && t < best && (op + t * dp).squaredNorm() <= r * r) {
        best = t;
        cos_inc = std::abs(da);
      }
    }
  }
  if (best < hit.t) {
    hit.t = best;
    hit.cos_incidence = std::min(1.0, cos_inc);
    hit.albedo = p.albedo;
    hit.dynamic = p.dynamic;
  }
}

/** Ray–ellipsoid canopy: a volume that returns a point after an exponential free path. */
void
intersectCanopy(const Primitive& p,
                const Eigen::Vector3d& o,
                const Eigen::Vector3d& d,
                const RayRandom& random,
                Hit& hit)
{
  const Eigen::Vector3d lo = (p.rotation.transpose() * (o - p.center)).cwiseQuotient(p.half);
  const Eigen::Vector3d ld = (p.rotation.transpose() * d).cwiseQuotient(p.half);
  const double A = ld.squaredNorm(), B = 2.0 * lo.dot(ld), C = lo.squaredNorm() - 1.0;
  const double disc = B * B - 4.0 * A * C;
  if (disc < 0.0)
    return;
  const double sq = std::sqrt(disc);
  const double t_in = std::max((-B - sq) / (2.0 * A), 0.0), t_out = (-B + sq) / (2.0 * A);
  if (t_out <= 0.0 || t_in >= hit.t)
    return;
  const double t = t_in - p.mean_free_path * std::log(random.uniform(7 + p.id));
  if (t < t_out && t < hit.t) {
    hit.t = t;
    hit.cos_incidence = 0.3 + 0.7 * random.uniform(1u << 30 | p.id); // leaves face every way
    hit.albedo = p.albedo;
    hit.dynamic = p.dynamic;
  }
}

// ---- the road centre line ----------------------------------------------------------------

/** A polyline with arc length, for placing things along the road. */
class CenterLine {
public:
  void
  build(std::vector<Eigen::Vector2d> points)
  {
    points_.clear();
    for (const Eigen::Vector2d& q : points)
      if (points_.empty() || (q - points_.back()).norm() > 0.5)
        points_.push_back(q);
    s_.assign(points_.size(), 0.0);
    for (std::size_t i = 1; i < points_.size(); ++i)
      s_[i] = s_[i - 1] + (points_[i] - points_[i - 1]).norm();
  }

  double
  begin() const
  {
    return s_.front();
  }
  double
  end() const
  {
    return s_.back();
  }
  const std::vector<Eigen::Vector2d>&
  points() const
  {
    return points_;
  }

  /** Position and unit tangent at arc length s (clamped to the line). */
  void
  at(double s, Eigen::Vector2d& position, Eigen::Vector2d& tangent) const
  {
    s = std::min(std::max(s, s_.front()), s_.back());
    std::size_t k = static_cast<std::size_t>(std::upper_bound(s_.begin(), s_.end(), s) - s_.begin());
    k = std::min(std::max<std::size_t>(k, 1), points_.size() - 1);
    const double len = s_[k] - s_[k - 1];
    const double f = len > 0.0 ? (s - s_[k - 1]) / len : 0.0;
    position = points_[k - 1] + f * (points_[k] - points_[k - 1]);
    tangent = (points_[k] - points_[k - 1]).normalized();
  }

private:
  std::vector<Eigen::Vector2d> points_;
  std::vector<double> s_;
};

/** Samples of the centre line in a hash grid, to keep objects off the road everywhere. */
class RoadClearance {
public:
  explicit RoadClearance(const CenterLine& line)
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

  /** Smallest distance from the centre line to a rectangle (centre c, unit axis e, half sizes). */
  double
  distanceToRectangle(const Eigen::Vector2d& c, const Eigen::Vector2d& e, double ha, double hb,
                      double search) const
  {
    const Eigen::Vector2d n(-e.y(), e.x());
    const double reach = std::hypot(ha, hb) + search;
    double best = kInf;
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

private:
  static long
  cell(double v)
  {
    return static_cast<long>(std::floor(v / 8.0));
  }
  static std::int64_t
  key(long x, long y)
  {
    return (static_cast<std::int64_t>(x) << 32) ^ static_cast<std::int64_t>(y & 0xffffffffL);
  }
  std::vector<Eigen::Vector2d> samples_;
  std::unordered_map<std::int64_t, std::vector<std::size_t>> grid_;
};

/** A moving object: shapes in its own frame (x forward, z up, origin on the ground). */
struct Mover {
  std::vector<Primitive> shapes; // centers/rotations in the object frame
  double s0 = 0.0;               // arc length at t = 0
  double speed = 0.0;            // m/s along the centre line, signed
  double lateral = 0.0;          // u, metres
};

Eigen::Matrix3d
rotZ(double angle)
{
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

std::int64_t
gridKey(long x, long y)
{
  return (static_cast<std::int64_t>(x) << 32) ^ static_cast<std::int64_t>(y & 0xffffffffL);
}

long
gridCell(double v)
{
  return static_cast<long>(std::floor(v / kGridCell));
}

} // namespace

// ---- LidarModel ------------------------------------------------------------------------------

std::vector<double>
LidarModel::beamElevations() const
{
  std::vector<double> elevations;
  const int n = num_beams;
  if (hdl64_blocks && n >= 4 && n % 2 == 0 && max_elevation_deg > -8.33 &&
      min_elevation_deg < -8.83) {
    const int half = n / 2;
    for (int k = 0; k < half; ++k)
      elevations.push_back((max_elevation_deg + (-8.33 - max_elevation_deg) * k / (half - 1)) * kDeg);
    for (int k = 0; k < half; ++k)
      elevations.push_back((-8.83 + (min_elevation_deg + 8.83) * k / (half - 1)) * kDeg);
    return elevations;
  }
  for (int k = 0; k < n; ++k)
    elevations.push_back(
        (max_elevation_deg + (n > 1 ? (min_elevation_deg - max_elevation_deg) * k / (n - 1) : 0.0)) *
        kDeg);
  return elevations;
}

int
LidarModel::numColumns() const
{
  return std::max(1, static_cast<int>(std::lround(360.0 / azimuth_step_deg)));
}

// ---- the scene -------------------------------------------------------------------------------

struct LidarSimulator::Impl {
  LidarSimulatorParameters params;
  PoseVector sensor_poses; // world
  CenterLine line;
  Eigen::Vector3d ground_normal;
  Eigen::Matrix3d tilt;     // rotates world z onto the ground normal
  double ground_offset = 0; // ground: normal · p = ground_offset
  std::vector<Primitive> statics;
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> static_grid;
  double max_static_radius = 0.0;
  std::vector<Mover> movers;
  std::vector<double> elevations;

  double
  groundHeight(double x, double y) const
  {
    return (ground_offset - ground_normal.x() * x - ground_normal.y() * y) / ground_normal.z();
  }

  /** Frame on the ground at centre-line arc length s, lateral u, heading along the road. */
  Eigen::Matrix4d
  roadFrame(double s, double u, double extra_yaw = 0.0) const
  {
    Eigen::Vector2d q, t;
    line.at(s, q, t);
    const Eigen::Vector2d left(-t.y(), t.x());
    const Eigen::Vector2d xy = q + u * left;
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = tilt * rotZ(std::atan2(t.y(), t.x()) + extra_yaw);
    T.topRightCorner<3, 1>() = Eigen::Vector3d(xy.x(), xy.y(), groundHeight(xy.x(), xy.y()));
    return T;
  }

  void
  addStatic(Primitive p)
  {
    p.updateRadius();
    p.id = static_cast<std::uint32_t>(statics.size());
    max_static_radius = std::max(max_static_radius, p.radius);
    static_grid[gridKey(gridCell(p.center.x()), gridCell(p.center.y()))].push_back(p.id);
    statics.push_back(p);
  }

  /** A box given in a road frame: centre (along, lateral, up) and half sizes. */
  static Primitive
  boxIn(const Eigen::Matrix4d& frame, const Eigen::Vector3d& local_center, const Eigen::Vector3d& half,
        float albedo)
  {
    Primitive p;
    p.kind = Primitive::BOX;
    p.rotation = frame.topLeftCorner<3, 3>();
    p.center = frame.topLeftCorner<3, 3>() * local_center + frame.topRightCorner<3, 1>();
    p.half = half;
    p.albedo = albedo;
    return p;
  }

  static Primitive
  cylinderAt(const Eigen::Vector3d& base, double radius, double height, float albedo)
  {
    Primitive p;
    p.kind = Primitive::CYLINDER;
    p.center = base + Eigen::Vector3d(0, 0, 0.5 * height);
    p.half = Eigen::Vector3d(radius, radius, 0.5 * height);
    p.albedo = albedo;
    return p;
  }

  double
  curb() const
  {
    return 2.0 * params.scene.lane_width + params.scene.parking_width;
  }

  void buildScene(const RoadClearance& clearance);
  std::vector<Primitive> placeMovers(double time) const;
  void addCar(std::vector<Primitive>& out, const Eigen::Matrix4d& frame, double length, LayoutRandom& rnd,
              bool dynamic) const;
};

void
LidarSimulator::Impl::addCar(std::vector<Primitive>& out, const Eigen::Matrix4d& frame, double length,
                             LayoutRandom& rnd, bool dynamic) const
{
  const float paint = static_cast<float>(rnd.uniform(0.2, 0.8));
  const double width = rnd.uniform(1.7, 1.9), body = rnd.uniform(0.75, 0.95), clearance_h = 0.3;
  Primitive b = boxIn(frame, Eigen::Vector3d(0, 0, clearance_h + 0.5 * body),
                      Eigen::Vector3d(0.5 * length, 0.5 * width, 0.5 * body), paint);
  b.dynamic = dynamic;
  out.push_back(b);
  const double cabin = rnd.uniform(0.45, 0.6);
  Primitive c = boxIn(frame, Eigen::Vector3d(-0.1 * length, 0, clearance_h + body + 0.5 * cabin),
                      Eigen::Vector3d(0.28 * length, 0.45 * width, 0.5 * cabin), 0.15f);
  c.dynamic = dynamic;
  out.push_back(c);
}

void
LidarSimulator::Impl::buildScene(const RoadClearance& clearance)
{
  const SceneParameters& sc = params.scene;
  LayoutRandom rnd(params.seed);
  const double road_edge = curb();
  // Keep a placed rectangle only where no part of the road comes closer than `need`.
  auto clear = [&](const Eigen::Matrix4d& frame, const Eigen::Vector3d& c, double ha, double hb,
                   double need) {
    const Eigen::Vector3d w = frame.topLeftCorner<3, 3>() * c + frame.topRightCorner<3, 1>();
    const Eigen::Vector2d e = frame.block<2, 1>(0, 0).normalized();
    return clearance.distanceToRectangle(w.head<2>(), e, ha, hb, need) >= need;
  };

  for (const double side : {1.0, -1.0}) {
    // Sidewalk slabs (their road-side face is the curb), 4 m long.
    for (double s = line.begin(); s < line.end(); s += 4.0) {
      const Eigen::Matrix4d f = roadFrame(s + 2.0, 0.0);
      const double hb = 0.5 * sc.sidewalk_width, hz = 0.5 * (sc.curb_height + 0.5);
      const Eigen::Vector3d c(0.0, side * (road_edge + hb), sc.curb_height - hz);
      if (clear(f, c, 2.05, hb, road_edge - 0.2))
        addStatic(boxIn(f, c, Eigen::Vector3d(2.05, hb, hz), 0.35f));
    }
    // Façades with gaps, setbacks and bay windows.
    for (double s = line.begin(); s < line.end();) {
      const double length = rnd.uniform(8.0, 30.0);
      const double gap = rnd.uniform(0.5, 6.0);
      if (rnd.chance(sc.building_fraction)) {
        const Eigen::Matrix4d f = roadFrame(s + 0.5 * length, 0.0, rnd.uniform(-0.03, 0.03));
        const double setback = rnd.uniform(0.0, 3.0), depth = rnd.uniform(8.0, 15.0);
        const double height = rnd.uniform(6.0, 22.0);
        const double front = road_edge + sc.sidewalk_width + setback;
        const Eigen::Vector3d c(0.0, side * (front + 0.5 * depth), 0.5 * height - 1.0);
        if (clear(f, c, 0.5 * length, 0.5 * depth, front - 0.5)) {
          const float albedo = static_cast<float>(rnd.uniform(0.25, 0.6));
          addStatic(boxIn(f, c, Eigen::Vector3d(0.5 * length, 0.5 * depth, 0.5 * height + 1.0), albedo));
          const int bays = static_cast<int>(rnd.uniform(0.0, 3.99));
          for (int b = 0; b < bays; ++b) {
            const double bw = rnd.uniform(1.5, 4.0), bd = rnd.uniform(0.4, 1.0);
            const double along = rnd.uniform(-0.5 * length + bw, 0.5 * length - bw);
            const double z0 = rnd.uniform(2.5, std::max(3.0, height - 3.0)), bh = rnd.uniform(1.5, 3.0);
            const Eigen::Vector3d bc(along, side * (front - 0.5 * bd), z0 + 0.5 * bh);
            if (length > 2.0 * bw + 1.0 && clear(f, bc, 0.5 * bw, 0.5 * bd, front - bd - 0.5))
              addStatic(boxIn(f, bc, Eigen::Vector3d(0.5 * bw, 0.5 * bd, 0.5 * bh), albedo + 0.1f));
          }
        }
      }
      s += length + gap;
    }
    // Poles, half of them with a sign.
    for (double s = line.begin() + rnd.uniform(0.0, sc.pole_spacing); s < line.end();
         s += rnd.uniform(0.5, 1.5) * sc.pole_spacing) {
      const double u = side * (road_edge + 0.5);
      const Eigen::Matrix4d f = roadFrame(s, u);
      if (!clear(f, Eigen::Vector3d::Zero(), 0.2, 0.2, road_edge + 0.2))
        continue;
      const double height = rnd.uniform(4.0, 9.0);
      addStatic(cylinderAt(f.topRightCorner<3, 1>() - Eigen::Vector3d(0, 0, 0.5),
                           rnd.uniform(0.06, 0.15), height + 0.5, 0.5f));
      if (rnd.chance(0.5))
        addStatic(boxIn(f, Eigen::Vector3d(0.0, -side * 0.35, std::min(height, 3.0)),
                        Eigen::Vector3d(0.03, 0.35, 0.35), 0.9f));
    }
    // Trees: trunk and a canopy of scattered returns.
    if (sc.vegetation) {
      for (double s = line.begin() + rnd.uniform(0.0, sc.tree_spacing); s < line.end();
           s += rnd.uniform(0.5, 1.5) * sc.tree_spacing) {
        const double u = side * (road_edge + rnd.uniform(1.2, sc.sidewalk_width - 0.8));
        const Eigen::Matrix4d f = roadFrame(s, u);
        if (!clear(f, Eigen::Vector3d::Zero(), 0.5, 0.5, road_edge + 0.5))
          continue;
        const double trunk = rnd.uniform(1.8, 3.2), crown = rnd.uniform(1.5, 3.2);
        const Eigen::Vector3d base = f.topRightCorner<3, 1>();
        addStatic(cylinderAt(base - Eigen::Vector3d(0, 0, 0.5), rnd.uniform(0.12, 0.3),
                             trunk + 0.5 + 0.5 * crown, 0.3f));
        Primitive canopy;
        canopy.kind = Primitive::CANOPY;
        canopy.center = base + Eigen::Vector3d(0, 0, trunk + 0.8 * crown);
        canopy.rotation = rotZ(rnd.uniform(0.0, M_PI));
        canopy.half = Eigen::Vector3d(crown, crown * rnd.uniform(0.8, 1.1), 0.85 * crown);
        canopy.mean_free_path = static_cast<float>(rnd.uniform(0.3, 0.9));
        canopy.albedo = 0.25f;
        addStatic(canopy);
      }
    }
    // Parked cars in the parking strip.
    for (double s = line.begin(); s < line.end();) {
      const double length = rnd.uniform(3.8, 4.9);
      if (rnd.chance(sc.parked_car_fraction)) {
        const double u = side * (2.0 * sc.lane_width + 0.5 * sc.parking_width);
        const Eigen::Matrix4d f = roadFrame(s + 0.5 * length, u, rnd.uniform(-0.05, 0.05));
        if (clear(f, Eigen::Vector3d::Zero(), 0.5 * length, 1.0, std::abs(u) - 1.3)) {
          std::vector<Primitive> car;
          addCar(car, f, length, rnd, false);
          for (const Primitive& p : car)
            addStatic(p);
        }
      }
      s += length + rnd.uniform(0.8, 6.0);
    }
  }

  if (!sc.dynamic_objects)
    return;
  const double span = line.end() - line.begin();
  const int cars = static_cast<int>(std::lround(sc.moving_cars_per_100m * span / 100.0));
  for (int k = 0; k < cars; ++k) {
    Mover m;
    const int lane = static_cast<int>(rnd.uniform(0.0, 2.99)); // 0: oncoming inner, 1: oncoming outer, 2: same way outer
    m.lateral = lane == 0 ? 0.5 * sc.lane_width : lane == 1 ? 1.5 * sc.lane_width : -1.5 * sc.lane_width;
    m.speed = (lane == 2 ? 1.0 : -1.0) * rnd.uniform(4.0, 13.0);
    m.s0 = rnd.uniform(line.begin(), line.end());
    Eigen::Matrix4d identity = Eigen::Matrix4d::Identity();
    addCar(m.shapes, identity, rnd.uniform(3.9, 4.8), rnd, true);
    movers.push_back(m);
  }
  const int walkers = static_cast<int>(std::lround(sc.pedestrians_per_100m * span / 100.0));
  for (int k = 0; k < walkers; ++k) {
    Mover m;
    const double side = rnd.chance(0.5) ? 1.0 : -1.0;
    m.lateral = side * (road_edge + rnd.uniform(0.6, sc.sidewalk_width - 0.4));
    m.speed = (rnd.chance(0.5) ? 1.0 : -1.0) * rnd.uniform(0.8, 1.8);
    m.s0 = rnd.uniform(line.begin(), line.end());
    const double height = rnd.uniform(1.55, 1.95);
    Primitive body = cylinderAt(Eigen::Vector3d(0, 0, sc.curb_height), rnd.uniform(0.18, 0.26), height,
                                static_cast<float>(rnd.uniform(0.2, 0.6)));
    body.dynamic = true;
    m.shapes.push_back(body);
    movers.push_back(m);
  }
}

// ---- LidarSimulator --------------------------------------------------------------------------

LidarSimulator::LidarSimulator(const PoseVector& path, const LidarSimulatorParameters& parameters)
  : impl_(new Impl)
{
  Impl& m = *impl_;
  m.params = parameters;
  const LidarModel& lidar = parameters.lidar;
  if (path.empty())
    throw std::invalid_argument("pcl_wgicp::LidarSimulator: the ego path is empty");
  if (lidar.num_beams < 1 || !(lidar.azimuth_step_deg > 0.0) || lidar.azimuth_step_deg > 90.0 ||
      !(lidar.max_range > lidar.min_range) || lidar.min_range < 0.0 ||
      !(lidar.range_noise_stddev >= 0.0) || !(lidar.dropout_probability >= 0.0) ||
      lidar.dropout_probability >= 1.0 || !(lidar.max_elevation_deg > lidar.min_elevation_deg) ||
      !(parameters.frame_rate_hz > 0.0) || !(parameters.sensor_height > 0.0))
    throw std::invalid_argument("pcl_wgicp::LidarSimulator: invalid lidar model, frame rate or "
                                "sensor height");
  m.elevations = lidar.beamElevations();

  // Ground plane through the first path position, rising ground_slope along slope_direction.
  const double a = parameters.scene.slope_direction_deg * kDeg, g = parameters.scene.ground_slope;
  m.ground_normal = Eigen::Vector3d(-g * std::cos(a), -g * std::sin(a), 1.0).normalized();
  m.tilt = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), m.ground_normal).toRotationMatrix();
  const Eigen::Vector3d start(path[0](0, 3), path[0](1, 3), 0.0);
  m.ground_offset = m.ground_normal.dot(start);

  // Ego poses: x, y and heading from the path, on the ground, with body roll and pitch.
  const double ego_u = -0.5 * parameters.scene.lane_width; // inner lane of the right-hand side
  std::vector<Eigen::Vector2d> centre;
  double travelled = 0.0;
  for (std::size_t i = 0; i < path.size(); ++i) {
    const Eigen::Vector2d xy(path[i](0, 3), path[i](1, 3));
    const double yaw = std::atan2(path[i](1, 0), path[i](0, 0));
    if (i > 0)
      travelled += (xy - Eigen::Vector2d(path[i - 1](0, 3), path[i - 1](1, 3))).norm();
    const double amp = parameters.body_motion_deg * kDeg;
    const double roll = amp * std::sin(2.0 * M_PI * travelled / 17.0);
    const double pitch = amp * std::sin(2.0 * M_PI * travelled / 23.0 + 1.0);
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = m.tilt * rotZ(yaw) *
                              Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix() *
                              Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()).toRotationMatrix();
    const double z = m.groundHeight(xy.x(), xy.y()) + parameters.sensor_height / m.ground_normal.z();
    T.topRightCorner<3, 1>() = Eigen::Vector3d(xy.x(), xy.y(), z);
    m.sensor_poses.push_back(T);
    const Eigen::Vector2d left(-std::sin(yaw), std::cos(yaw));
    centre.push_back(xy - ego_u * left);
  }
  // Extend the road straight ahead and behind so the sensor sees a street at both ends.
  auto heading = [&](std::size_t i) {
    return Eigen::Vector2d(path[i](0, 0), path[i](1, 0)).normalized();
  };
  std::vector<Eigen::Vector2d> extended;
  for (double d = kExtension; d > 0.0; d -= 2.0)
    extended.push_back(centre.front() - d * heading(0));
  extended.insert(extended.end(), centre.begin(), centre.end());
  for (double d = 2.0; d <= kExtension; d += 2.0)
    extended.push_back(centre.back() + d * heading(path.size() - 1));
  m.line.build(extended);
  m.buildScene(RoadClearance(m.line));
}

LidarSimulator::~LidarSimulator() = default;

PoseVector
LidarSimulator::builtinPath(std::size_t n)
{
  PoseVector poses;
  double x = 0.0, y = 0.0, s = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double yaw = 0.35 * std::sin(s / 70.0) + 0.25 * std::sin(s / 31.0 + 0.5) - 0.22;
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = rotZ(yaw);
    T(0, 3) = x;
    T(1, 3) = y;
    poses.push_back(T);
    const double speed = 8.0 + 2.0 * std::sin(0.03 * static_cast<double>(i)); // m/s
    const double step = speed * 0.1;
    x += step * std::cos(yaw);
    y += step * std::sin(yaw);
    s += step;
  }
  return poses;
}

std::size_t
LidarSimulator::size() const
{
  return impl_->sensor_poses.size();
}

const Eigen::Matrix4d&
LidarSimulator::getSensorPose(std::size_t i) const
{
  return impl_->sensor_poses.at(i);
}

PoseVector
LidarSimulator::getPoses() const
{
  PoseVector poses;
  const Eigen::Matrix4d first_inverse = impl_->sensor_poses.front().inverse();
  for (const Eigen::Matrix4d& T : impl_->sensor_poses) {
    Eigen::Matrix4d P = first_inverse * T;
    P.row(3) << 0, 0, 0, 1;
    poses.push_back(poses.empty() ? Eigen::Matrix4d::Identity().eval() : P);
  }
  return poses;
}

double
LidarSimulator::getFrameTime(std::size_t i) const
{
  return static_cast<double>(i) / impl_->params.frame_rate_hz;
}

std::size_t
LidarSimulator::getNumStaticPrimitives() const
{
  return impl_->statics.size();
}

std::size_t
LidarSimulator::getNumMovingObjects() const
{
  return impl_->movers.size();
}

double
LidarSimulator::groundHeight(double x, double y) const
{
  return impl_->groundHeight(x, y);
}

const LidarSimulatorParameters&
LidarSimulator::getParameters() const
{
  return impl_->params;
}

/** World primitives of the moving objects at time t (those on the road at that time). */
std::vector<Primitive>
LidarSimulator::Impl::placeMovers(double time) const
{
  const Impl& m = *this;
  std::vector<Primitive> out;
  for (std::size_t k = 0; k < m.movers.size(); ++k) {
    const Mover& mover = m.movers[k];
    const double s = mover.s0 + mover.speed * time;
    if (s < m.line.begin() || s > m.line.end())
      continue;
    const Eigen::Matrix4d f = m.roadFrame(s, mover.lateral, mover.speed < 0.0 ? M_PI : 0.0);
    for (const Primitive& shape : mover.shapes) {
      Primitive p = shape;
      p.center = f.topLeftCorner<3, 3>() * shape.center + f.topRightCorner<3, 1>();
      p.rotation = f.topLeftCorner<3, 3>() * shape.rotation;
      p.id = static_cast<std::uint32_t>(0x40000000u + 8 * k + out.size() % 8);
      p.updateRadius();
      out.push_back(p);
    }
  }
  return out;
}

double
LidarSimulator::castRay(const Eigen::Vector3d& origin,
                        const Eigen::Vector3d& direction,
                        double time,
                        bool* dynamic) const
{
  const Impl& m = *impl_;
  const Eigen::Vector3d d = direction.normalized();
  Hit hit;
  const double dn = m.ground_normal.dot(d);
  if (std::abs(dn) > 1e-12) {
    const double t = (m.ground_offset - m.ground_normal.dot(origin)) / dn;
    if (t > 1e-9)
      hit.t = t;
  }
  std::vector<Primitive> all = m.statics;
  const std::vector<Primitive> moving = m.placeMovers(time);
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
LidarSimulator::simulateFrame(std::size_t frame) const
{
  const Impl& m = *impl_;
  const LidarModel& lidar = m.params.lidar;
  const Eigen::Matrix4d& pose = m.sensor_poses.at(frame);
  const Eigen::Matrix3d R = pose.topLeftCorner<3, 3>();
  const Eigen::Vector3d o = pose.topRightCorner<3, 1>();
  const Eigen::Matrix3d Rt = R.transpose();

  // Broad phase: primitives within range, moved into the sensor frame, bucketed by azimuth.
  std::vector<Primitive> candidates;
  const double reach = lidar.max_range + m.max_static_radius;
  for (long gx = gridCell(o.x() - reach); gx <= gridCell(o.x() + reach); ++gx)
    for (long gy = gridCell(o.y() - reach); gy <= gridCell(o.y() + reach); ++gy) {
      const auto it = m.static_grid.find(gridKey(gx, gy));
      if (it != m.static_grid.end())
        for (const std::uint32_t id : it->second)
          candidates.push_back(m.statics[id]);
    }
  for (const Primitive& p : m.placeMovers(getFrameTime(frame)))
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
      bins[static_cast<std::size_t>(((b % kAzimuthBins) + kAzimuthBins) % kAzimuthBins)].push_back(index);
  }
  const Eigen::Vector3d ground_n = Rt * m.ground_normal;
  const double ground_c = m.ground_offset - m.ground_normal.dot(o);

  const int num_beams = static_cast<int>(m.elevations.size());
  const int num_columns = lidar.numColumns();
  const double azimuth_step = 2.0 * M_PI / num_columns;
  std::vector<std::vector<pcl::PointXYZI>> beam_points(num_beams);
  std::vector<std::vector<std::uint8_t>> beam_labels(num_beams);
  const std::uint64_t frame_key = mix(mix(m.params.seed) ^ (0xF00Dull + frame));

#pragma omp parallel for schedule(dynamic, 1)
  for (int beam = 0; beam < num_beams; ++beam) {
    const double el = m.elevations[beam];
    const double ce = std::cos(el), se = std::sin(el);
    for (int col = 0; col < num_columns; ++col) {
      // Velodyne order: starting behind the car, turning clockwise seen from above.
      double az = M_PI - (col + 0.5) * azimuth_step;
      const Eigen::Vector3d d(ce * std::cos(az), ce * std::sin(az), se);
      const RayRandom random{mix(frame_key ^ mix((static_cast<std::uint64_t>(beam) << 32) |
                                                 static_cast<std::uint64_t>(col)))};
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
      for (const std::uint32_t index :
           bins[static_cast<std::size_t>(std::min<long>(std::max<long>(bin, 0), kAzimuthBins - 1))]) {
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
      const double intensity = hit.albedo * (0.25 + 0.75 * hit.cos_incidence) + 0.03 * random.gaussian(4);
      p.intensity = static_cast<float>(std::min(1.0, std::max(0.0, intensity)));
      beam_points[beam].push_back(p);
      beam_labels[beam].push_back(hit.dynamic ? 1 : 0);
    }
  }

  SimulatedFrame out;
  out.cloud.reset(new pcl::PointCloud<pcl::PointXYZI>);
  for (int beam = 0; beam < num_beams; ++beam) {
    out.cloud->insert(out.cloud->end(), beam_points[beam].begin(), beam_points[beam].end());
    out.labels.insert(out.labels.end(), beam_labels[beam].begin(), beam_labels[beam].end());
  }
  out.cloud->width = static_cast<std::uint32_t>(out.cloud->size());
  out.cloud->height = 1;
  out.cloud->is_dense = true;
  out.cloud->header.seq = static_cast<std::uint32_t>(frame);
  out.cloud->header.frame_id = "velodyne";
  return out;
}

void
writeSimulatedSequence(const LidarSimulator& simulator,
                       const std::string& folder,
                       const std::function<void(std::size_t, std::size_t)>& progress)
{
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(folder) / "velodyne", ec);
  fs::create_directories(fs::path(folder) / "labels", ec);
  if (ec)
    throw SequenceError(folder + ": cannot create the output folders (" + ec.message() + ")");
  saveKittiPoses((fs::path(folder) / "poses.txt").string(), simulator.getPoses());
  {
    const std::string path = (fs::path(folder) / "times.txt").string();
    std::FILE* file = std::fopen(path.c_str(), "w");
    if (!file)
      throw SequenceError(path + ": cannot open for writing");
    for (std::size_t i = 0; i < simulator.size(); ++i)
      std::fprintf(file, "%.6e\n", simulator.getFrameTime(i));
    if (std::fclose(file) != 0)
      throw SequenceError(path + ": write error");
  }
  for (std::size_t i = 0; i < simulator.size(); ++i) {
    const SimulatedFrame frame = simulator.simulateFrame(i);
    char name[32];
    std::snprintf(name, sizeof(name), "%06zu", i);
    saveKittiBin((fs::path(folder) / "velodyne" / (std::string(name) + ".bin")).string(), *frame.cloud);
    const std::string label_path = (fs::path(folder) / "labels" / (std::string(name) + ".label")).string();
    std::ofstream labels(label_path, std::ios::binary | std::ios::trunc);
    labels.write(reinterpret_cast<const char*>(frame.labels.data()),
                 static_cast<std::streamsize>(frame.labels.size()));
    if (!labels)
      throw SequenceError(label_path + ": write error");
    if (progress)
      progress(i + 1, simulator.size());
  }
}

} // namespace pcl_wgicp
