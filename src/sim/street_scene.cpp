#include <pcl_wgicp/sim/street_scene.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace pcl_wgicp
{
namespace sim
{

namespace
{

constexpr double kGridCell = 20.0; // metres per cell of the static object grid
// Half the length of the ego car around the sensor, metres: traffic keeps its gap to
// it.
constexpr double kEgoHalfLength = 2.4;

std::int64_t
gridKey(long x, long y)
{
  return (static_cast<std::int64_t>(x) << 32)
         ^ static_cast<std::int64_t>(y & 0xffffffffL);
}

long
gridCell(double v)
{
  return static_cast<long>(std::floor(v / kGridCell));
}

} // namespace

GroundPlane::GroundPlane(double slope,
                         double direction_rad,
                         const Eigen::Vector3d& through)
{
  const double a = direction_rad, g = slope;
  normal = Eigen::Vector3d(-g * std::cos(a), -g * std::sin(a), 1.0).normalized();
  tilt = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), normal)
             .toRotationMatrix();
  offset = normal.dot(through);
}

StreetScene::StreetScene(const SceneParameters& parameters,
                         std::uint64_t seed,
                         const GroundPlane& ground,
                         std::vector<Eigen::Vector2d> centre_line,
                         const EgoTrack& ego)
    : params_(parameters), ground_(ground)
{
  line_.build(std::move(centre_line));
  trackEgo(ego);
  build(seed, RoadClearance(line_));
  buildTraffic(seed);
}

void
StreetScene::trackEgo(const EgoTrack& ego)
{
  ego_rate_ = ego.frame_rate_hz;
  ego_lateral_ = ego.lateral;
  for (std::size_t i = 0; i < ego.points.size(); ++i) {
    // Frame 0 anywhere on the line, then each frame just after the previous one, so a
    // path that comes back to a place stays on its own part of the line.
    double s;
    if (i == 0) {
      s = line_.project(ego.points[0], line_.begin(), line_.end());
    } else {
      const double step = (ego.points[i] - ego.points[i - 1]).norm();
      s = line_.project(
          ego.points[i], ego_s_.back() - 1.0, ego_s_.back() + 2.0 * step + 1.0);
      ego_max_speed_
          = std::max(ego_max_speed_, std::abs(s - ego_s_.back()) * ego_rate_);
    }
    ego_s_.push_back(s);
  }
}

double
StreetScene::egoArcLength(double time) const
{
  if (ego_s_.empty())
    return 0.0;
  if (ego_s_.size() == 1)
    return ego_s_.front();
  const double u = time * ego_rate_;
  const double i
      = std::min(std::max(std::floor(u), 0.0), static_cast<double>(ego_s_.size() - 2));
  const std::size_t k = static_cast<std::size_t>(i);
  return ego_s_[k] + (u - i) * (ego_s_[k + 1] - ego_s_[k]);
}

double
StreetScene::moverArcLength(std::size_t k, double time) const
{
  const Mover& mover = movers_[k];
  if (!mover.with_ego)
    return mover.s0 + mover.speed * time;
  return egoArcLength(time) + mover.s0
         + mover.drift_amplitude
               * std::sin(2.0 * M_PI * time / mover.drift_period + mover.drift_phase);
}

double
StreetScene::moverSpeedBound(std::size_t k) const
{
  const Mover& mover = movers_[k];
  if (!mover.with_ego)
    return std::abs(mover.speed);
  return ego_max_speed_ + 2.0 * M_PI * mover.drift_amplitude / mover.drift_period;
}

void
StreetScene::appendStaticsNear(double x,
                               double y,
                               double reach,
                               std::vector<Primitive>& out) const
{
  for (long gx = gridCell(x - reach); gx <= gridCell(x + reach); ++gx)
    for (long gy = gridCell(y - reach); gy <= gridCell(y + reach); ++gy) {
      const auto it = static_grid_.find(gridKey(gx, gy));
      if (it != static_grid_.end())
        for (const std::uint32_t id : it->second)
          out.push_back(statics_[id]);
    }
}

Eigen::Matrix4d
StreetScene::roadFrame(double s, double u, double extra_yaw) const
{
  Eigen::Vector2d q, t;
  line_.at(s, q, t);
  const Eigen::Vector2d left(-t.y(), t.x());
  const Eigen::Vector2d xy = q + u * left;
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = ground_.tilt * rotZ(std::atan2(t.y(), t.x()) + extra_yaw);
  T.topRightCorner<3, 1>()
      = Eigen::Vector3d(xy.x(), xy.y(), ground_.height(xy.x(), xy.y()));
  return T;
}

std::vector<Primitive>
StreetScene::placeMovers(double time) const
{
  std::vector<Primitive> out;
  for (std::size_t k = 0; k < movers_.size(); ++k)
    placeMover(k, time, out);
  return out;
}

bool
StreetScene::placeMover(std::size_t k, double time, std::vector<Primitive>& out) const
{
  const Mover& mover = movers_[k];
  const double s = moverArcLength(k, time);
  if (s < line_.begin() || s > line_.end())
    return false;
  const Eigen::Matrix4d f = roadFrame(s, mover.lateral, mover.speed < 0.0 ? M_PI : 0.0);
  for (const Primitive& shape : mover.shapes) {
    Primitive p = shape;
    p.center = f.topLeftCorner<3, 3>() * shape.center + f.topRightCorner<3, 1>();
    p.rotation = f.topLeftCorner<3, 3>() * shape.rotation;
    p.id = static_cast<std::uint32_t>(0x40000000u + 8 * k + out.size() % 8);
    p.updateRadius();
    out.push_back(p);
  }
  return true;
}

void
StreetScene::addStatic(Primitive p)
{
  p.updateRadius();
  p.id = static_cast<std::uint32_t>(statics_.size());
  max_static_radius_ = std::max(max_static_radius_, p.radius);
  static_grid_[gridKey(gridCell(p.center.x()), gridCell(p.center.y()))].push_back(p.id);
  statics_.push_back(p);
}

double
StreetScene::curb() const
{
  return 2.0 * params_.lane_width + params_.parking_width;
}

void
StreetScene::addCar(std::vector<Primitive>& out,
                    const Eigen::Matrix4d& frame,
                    double length,
                    LayoutRandom& rnd,
                    bool dynamic) const
{
  const float paint = static_cast<float>(rnd.uniform(0.2, 0.8));
  const double width = rnd.uniform(1.7, 1.9), body = rnd.uniform(0.75, 0.95),
               clearance_h = 0.3;
  Primitive b = boxIn(frame,
                      Eigen::Vector3d(0, 0, clearance_h + 0.5 * body),
                      Eigen::Vector3d(0.5 * length, 0.5 * width, 0.5 * body),
                      paint);
  b.dynamic = dynamic;
  out.push_back(b);
  const double cabin = rnd.uniform(0.45, 0.6);
  Primitive c
      = boxIn(frame,
              Eigen::Vector3d(-0.1 * length, 0, clearance_h + body + 0.5 * cabin),
              Eigen::Vector3d(0.28 * length, 0.45 * width, 0.5 * cabin),
              0.15f);
  c.dynamic = dynamic;
  out.push_back(c);
}

void
StreetScene::build(std::uint64_t seed, const RoadClearance& clearance)
{
  const SceneParameters& sc = params_;
  LayoutRandom rnd(seed);
  const double road_edge = curb();
  // Keep a placed rectangle only where no part of the road comes closer than `need`.
  auto clear = [&](const Eigen::Matrix4d& frame,
                   const Eigen::Vector3d& c,
                   double ha,
                   double hb,
                   double need) {
    const Eigen::Vector3d w
        = frame.topLeftCorner<3, 3>() * c + frame.topRightCorner<3, 1>();
    const Eigen::Vector2d e = frame.block<2, 1>(0, 0).normalized();
    return clearance.distanceToRectangle(w.head<2>(), e, ha, hb, need) >= need;
  };

  for (const double side : { 1.0, -1.0 }) {
    // Sidewalk slabs (their road-side face is the curb), 4 m long.
    for (double s = line_.begin(); s < line_.end(); s += 4.0) {
      const Eigen::Matrix4d f = roadFrame(s + 2.0, 0.0);
      const double hb = 0.5 * sc.sidewalk_width, hz = 0.5 * (sc.curb_height + 0.5);
      const Eigen::Vector3d c(0.0, side * (road_edge + hb), sc.curb_height - hz);
      if (clear(f, c, 2.05, hb, road_edge - 0.2))
        addStatic(boxIn(f, c, Eigen::Vector3d(2.05, hb, hz), 0.35f));
    }
    // Façades with gaps, setbacks and bay windows.
    for (double s = line_.begin(); s < line_.end();) {
      const double length = rnd.uniform(8.0, 30.0);
      const double gap = rnd.uniform(0.5, 6.0);
      if (rnd.chance(sc.building_fraction)) {
        const Eigen::Matrix4d f
            = roadFrame(s + 0.5 * length, 0.0, rnd.uniform(-0.03, 0.03));
        const double setback = rnd.uniform(0.0, 3.0), depth = rnd.uniform(8.0, 15.0);
        const double height = rnd.uniform(6.0, 22.0);
        const double front = road_edge + sc.sidewalk_width + setback;
        const Eigen::Vector3d c(0.0, side * (front + 0.5 * depth), 0.5 * height - 1.0);
        if (clear(f, c, 0.5 * length, 0.5 * depth, front - 0.5)) {
          const float albedo = static_cast<float>(rnd.uniform(0.25, 0.6));
          addStatic(
              boxIn(f,
                    c,
                    Eigen::Vector3d(0.5 * length, 0.5 * depth, 0.5 * height + 1.0),
                    albedo));
          const int bays = static_cast<int>(rnd.uniform(0.0, 3.99));
          for (int b = 0; b < bays; ++b) {
            const double bw = rnd.uniform(1.5, 4.0), bd = rnd.uniform(0.4, 1.0);
            const double along = rnd.uniform(-0.5 * length + bw, 0.5 * length - bw);
            const double z0 = rnd.uniform(2.5, std::max(3.0, height - 3.0)),
                         bh = rnd.uniform(1.5, 3.0);
            const Eigen::Vector3d bc(along, side * (front - 0.5 * bd), z0 + 0.5 * bh);
            if (length > 2.0 * bw + 1.0
                && clear(f, bc, 0.5 * bw, 0.5 * bd, front - bd - 0.5))
              addStatic(boxIn(
                  f, bc, Eigen::Vector3d(0.5 * bw, 0.5 * bd, 0.5 * bh), albedo + 0.1f));
          }
        }
      }
      s += length + gap;
    }
    // Poles, half of them with a sign.
    for (double s = line_.begin() + rnd.uniform(0.0, sc.pole_spacing); s < line_.end();
         s += rnd.uniform(0.5, 1.5) * sc.pole_spacing) {
      const double u = side * (road_edge + 0.5);
      const Eigen::Matrix4d f = roadFrame(s, u);
      if (!clear(f, Eigen::Vector3d::Zero(), 0.2, 0.2, road_edge + 0.2))
        continue;
      const double height = rnd.uniform(4.0, 9.0);
      addStatic(cylinderAt(f.topRightCorner<3, 1>() - Eigen::Vector3d(0, 0, 0.5),
                           rnd.uniform(0.06, 0.15),
                           height + 0.5,
                           0.5f));
      if (rnd.chance(0.5))
        addStatic(boxIn(f,
                        Eigen::Vector3d(0.0, -side * 0.35, std::min(height, 3.0)),
                        Eigen::Vector3d(0.03, 0.35, 0.35),
                        0.9f));
    }
    // Trees: trunk and a canopy of scattered returns.
    if (sc.vegetation) {
      for (double s = line_.begin() + rnd.uniform(0.0, sc.tree_spacing);
           s < line_.end();
           s += rnd.uniform(0.5, 1.5) * sc.tree_spacing) {
        const double u = side * (road_edge + rnd.uniform(1.2, sc.sidewalk_width - 0.8));
        const Eigen::Matrix4d f = roadFrame(s, u);
        if (!clear(f, Eigen::Vector3d::Zero(), 0.5, 0.5, road_edge + 0.5))
          continue;
        const double trunk = rnd.uniform(1.8, 3.2), crown = rnd.uniform(1.5, 3.2);
        const Eigen::Vector3d base = f.topRightCorner<3, 1>();
        addStatic(cylinderAt(base - Eigen::Vector3d(0, 0, 0.5),
                             rnd.uniform(0.12, 0.3),
                             trunk + 0.5 + 0.5 * crown,
                             0.3f));
        Primitive canopy;
        canopy.kind = Primitive::CANOPY;
        canopy.center = base + Eigen::Vector3d(0, 0, trunk + 0.8 * crown);
        canopy.rotation = rotZ(rnd.uniform(0.0, M_PI));
        canopy.half
            = Eigen::Vector3d(crown, crown * rnd.uniform(0.8, 1.1), 0.85 * crown);
        canopy.mean_free_path = static_cast<float>(rnd.uniform(0.3, 0.9));
        canopy.albedo = 0.25f;
        addStatic(canopy);
      }
    }
    // Parked cars in the parking strip.
    for (double s = line_.begin(); s < line_.end();) {
      const double length = rnd.uniform(3.8, 4.9);
      if (rnd.chance(sc.parked_car_fraction)) {
        const double u = side * (2.0 * sc.lane_width + 0.5 * sc.parking_width);
        const Eigen::Matrix4d f
            = roadFrame(s + 0.5 * length, u, rnd.uniform(-0.05, 0.05));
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
  const double span = line_.end() - line_.begin();
  const int cars
      = static_cast<int>(std::lround(sc.moving_cars_per_100m * span / 100.0));
  for (int k = 0; k < cars; ++k) {
    Mover m;
    int lane = static_cast<int>(rnd.uniform(
        0.0, 2.99)); // 0: oncoming inner, 1: oncoming outer, 2: same way outer
    if (sc.traffic_vehicles > 0 && !ego_s_.empty())
      lane = 1; // the traffic takes the other lanes
    m.lateral = lane == 0   ? 0.5 * sc.lane_width
                : lane == 1 ? 1.5 * sc.lane_width
                            : -1.5 * sc.lane_width;
    m.speed = (lane == 2 ? 1.0 : -1.0) * rnd.uniform(4.0, 13.0);
    m.s0 = rnd.uniform(line_.begin(), line_.end());
    Eigen::Matrix4d identity = Eigen::Matrix4d::Identity();
    addCar(m.shapes, identity, rnd.uniform(3.9, 4.8), rnd, true);
    movers_.push_back(m);
  }
  const int walkers
      = static_cast<int>(std::lround(sc.pedestrians_per_100m * span / 100.0));
  for (int k = 0; k < walkers; ++k) {
    Mover m;
    const double side = rnd.chance(0.5) ? 1.0 : -1.0;
    m.lateral = side * (road_edge + rnd.uniform(0.6, sc.sidewalk_width - 0.4));
    m.speed = (rnd.chance(0.5) ? 1.0 : -1.0) * rnd.uniform(0.8, 1.8);
    m.s0 = rnd.uniform(line_.begin(), line_.end());
    const double height = rnd.uniform(1.55, 1.95);
    Primitive body = cylinderAt(Eigen::Vector3d(0, 0, sc.curb_height),
                                rnd.uniform(0.18, 0.26),
                                height,
                                static_cast<float>(rnd.uniform(0.2, 0.6)));
    body.dynamic = true;
    m.shapes.push_back(body);
    movers_.push_back(m);
  }
}

void
StreetScene::buildTraffic(std::uint64_t seed)
{
  const SceneParameters& sc = params_;
  if (sc.traffic_vehicles <= 0 || ego_s_.empty())
    return;
  // Its own random stream: the rest of the street is the same with or without traffic.
  LayoutRandom rnd(seed ^ 0x7AFF1C0ull);
  // A queue of cars in one lane, bumper to bumper: where its front and back end (arc
  // length offsets from the ego).
  struct Queue {
    double lateral, ahead, behind;
    bool started;
  };
  std::vector<Queue> queues{ { ego_lateral_, kEgoHalfLength, -kEgoHalfLength, true } };
  // The neighbouring lanes, left and right, where the road has them.
  for (const double side : { 1.0, -1.0 }) {
    const double u = ego_lateral_ + side * sc.lane_width;
    if (std::abs(u) < 2.0 * sc.lane_width)
      queues.push_back({ u, 0.0, 0.0, false });
  }
  int placed = 0;
  const Eigen::Matrix4d identity = Eigen::Matrix4d::Identity();
  auto add = [&](Queue& queue, bool ahead) {
    if (placed >= sc.traffic_vehicles)
      return;
    const double length = rnd.uniform(3.9, 4.8);
    double centre;
    if (!queue.started) { // the first car of a side lane: beside the ego
      centre = rnd.uniform(-1.0, 1.0);
      queue.ahead = centre + 0.5 * length;
      queue.behind = centre - 0.5 * length;
      queue.started = true;
    } else if (ahead) {
      centre = queue.ahead + rnd.uniform(sc.traffic_gap_min, sc.traffic_gap_max)
               + 0.5 * length;
      queue.ahead = centre + 0.5 * length;
    } else {
      centre = queue.behind - rnd.uniform(sc.traffic_gap_min, sc.traffic_gap_max)
               - 0.5 * length;
      queue.behind = centre - 0.5 * length;
    }
    // Each car drifts by at most traffic_drift < gap / 2, so no gap closes.
    Mover m;
    m.with_ego = true;
    m.s0 = centre;
    m.lateral = queue.lateral;
    m.drift_amplitude = sc.traffic_drift * rnd.uniform(0.5, 1.0);
    m.drift_period = sc.traffic_drift_period * rnd.uniform(0.7, 1.3);
    m.drift_phase = rnd.uniform(0.0, 2.0 * M_PI);
    addCar(m.shapes, identity, length, rnd, true);
    movers_.push_back(m);
    ++placed;
  };
  // Nearest first: ahead of and behind the ego in its lane, beside it, then ahead of
  // and behind those in the side lanes, and so on outwards.
  while (placed < sc.traffic_vehicles) {
    add(queues[0], true);
    add(queues[0], false);
    for (std::size_t q = 1; q < queues.size(); ++q)
      if (!queues[q].started)
        add(queues[q], true);
    for (std::size_t q = 1; q < queues.size(); ++q)
      add(queues[q], true);
    for (std::size_t q = 1; q < queues.size(); ++q)
      add(queues[q], false);
  }
}

} // namespace sim
} // namespace pcl_wgicp
