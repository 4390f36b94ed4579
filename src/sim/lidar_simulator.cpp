#include <pcl_wgicp/core/angles.h>
#include <pcl_wgicp/sim/lidar_simulator.h>

#include <Eigen/Geometry>

#include <cmath>
#include <stdexcept>

namespace pcl_wgicp
{
namespace sim
{

namespace
{

// The road continues this far before the first and after the last frame, metres.
constexpr double kExtension = 150.0;
} // namespace

struct LidarSimulator::Impl {
  LidarSimulatorParameters params;
  PoseVector sensor_poses; // world
  std::unique_ptr<StreetScene> scene;
  std::unique_ptr<RayCaster> caster;

  /** The sensor's motion around frame i: the intervals before and after it (the first
   * and last frame extrapolate with their neighbour's, a single frame stands still). */
  SensorSweep sweepOf(std::size_t i) const
  {
    SensorSweep sweep;
    sweep.period = params.sweep_period;
    sweep.frame_period = 1.0 / params.frame_rate_hz;
    const std::size_t n = sensor_poses.size();
    auto relative = [&](std::size_t a) { // T_a_(a+1)
      Eigen::Matrix4d T = sensor_poses.at(a).inverse() * sensor_poses.at(a + 1);
      T.row(3) << 0, 0, 0, 1;
      return T;
    };
    if (n < 2)
      return sweep;
    sweep.before = relative(i > 0 ? i - 1 : 0);
    sweep.after = relative(i + 1 < n ? i : n - 2);
    return sweep;
  }
};

LidarSimulator::LidarSimulator(const PoseVector& path,
                               const LidarSimulatorParameters& parameters)
    : impl_(new Impl)
{
  Impl& m = *impl_;
  m.params = parameters;
  const LidarModel& lidar = parameters.lidar;
  if (path.empty())
    throw std::invalid_argument("pcl_wgicp::LidarSimulator: the ego path is empty");
  if (lidar.num_beams < 1 || !(lidar.azimuth_step_deg > 0.0)
      || lidar.azimuth_step_deg > 90.0 || !(lidar.max_range > lidar.min_range)
      || lidar.min_range < 0.0 || !(lidar.range_noise_stddev >= 0.0)
      || !(lidar.dropout_probability >= 0.0) || lidar.dropout_probability >= 1.0
      || !(lidar.max_elevation_deg > lidar.min_elevation_deg)
      || !(parameters.frame_rate_hz > 0.0) || !(parameters.sensor_height > 0.0))
    throw std::invalid_argument(
        "pcl_wgicp::LidarSimulator: invalid lidar model, frame rate or "
        "sensor height");
  if (!(parameters.sweep_period >= 0.0)
      || parameters.sweep_period > (1.0 + 1e-12) / parameters.frame_rate_hz)
    throw std::invalid_argument(
        "pcl_wgicp::LidarSimulator: sweep_period must be in [0, "
        "1 / frame_rate_hz] seconds");
  const SceneParameters& sc = parameters.scene;
  if (sc.traffic_vehicles < 0 || sc.traffic_vehicles > 100
      || !(sc.traffic_gap_min > 0.0) || !(sc.traffic_gap_max >= sc.traffic_gap_min)
      || !(sc.traffic_gap_max <= 50.0) || !(sc.traffic_drift >= 0.0)
      || !(2.0 * sc.traffic_drift < sc.traffic_gap_min)
      || !(sc.traffic_drift_period > 0.0) || !std::isfinite(sc.traffic_drift_period))
    throw std::invalid_argument(
        "pcl_wgicp::LidarSimulator: traffic needs 0-100 vehicles, gaps 0 < min <= max "
        "<= 50 m, a drift below half the smallest gap and a finite drift period > 0");

  // Ground plane through the first path position, rising ground_slope along
  // slope_direction.
  const Eigen::Vector3d start(path[0](0, 3), path[0](1, 3), 0.0);
  const GroundPlane ground(parameters.scene.ground_slope,
                           parameters.scene.slope_direction_deg
                               * core::kRadiansPerDegree,
                           start);

  // Ego poses: x, y and heading from the path, on the ground, with body roll and pitch.
  const double ego_u
      = -0.5 * parameters.scene.lane_width; // inner lane of the right-hand side
  std::vector<Eigen::Vector2d> centre;
  double travelled = 0.0;
  for (std::size_t i = 0; i < path.size(); ++i) {
    const Eigen::Vector2d xy(path[i](0, 3), path[i](1, 3));
    const double yaw = std::atan2(path[i](1, 0), path[i](0, 0));
    if (i > 0)
      travelled += (xy - Eigen::Vector2d(path[i - 1](0, 3), path[i - 1](1, 3))).norm();
    const double amp = parameters.body_motion_deg * core::kRadiansPerDegree;
    const double roll = amp * std::sin(2.0 * M_PI * travelled / 17.0);
    const double pitch = amp * std::sin(2.0 * M_PI * travelled / 23.0 + 1.0);
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>()
        = ground.tilt * rotZ(yaw)
          * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()).toRotationMatrix()
          * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()).toRotationMatrix();
    const double z
        = ground.height(xy.x(), xy.y()) + parameters.sensor_height / ground.normal.z();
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
  EgoTrack ego;
  ego.points = centre;
  ego.frame_rate_hz = parameters.frame_rate_hz;
  ego.lateral = ego_u;
  m.scene.reset(new StreetScene(
      parameters.scene, parameters.seed, ground, std::move(extended), ego));
  m.caster.reset(new RayCaster(*m.scene, lidar));
}

LidarSimulator::~LidarSimulator() = default;

PoseVector
LidarSimulator::builtinPath(std::size_t n)
{
  PoseVector poses;
  double x = 0.0, y = 0.0, s = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double yaw
        = 0.35 * std::sin(s / 70.0) + 0.25 * std::sin(s / 31.0 + 0.5) - 0.22;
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

PoseVector
LidarSimulator::circlePath(std::size_t n, double radius, double step)
{
  PoseVector poses;
  poses.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double a = static_cast<double>(i) * step / radius;
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topLeftCorner<3, 3>() = rotZ(a);
    T(0, 3) = radius * std::sin(a);
    T(1, 3) = radius * (1.0 - std::cos(a));
    poses.push_back(T);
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

Eigen::Matrix4d
LidarSimulator::getSensorPoseAt(std::size_t i, double tau) const
{
  const Eigen::Matrix4d& pose = impl_->sensor_poses.at(i);
  if (tau == 0.0)
    return pose;
  return pose * impl_->sweepOf(i).at(tau);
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
  return impl_->scene->statics().size();
}

std::size_t
LidarSimulator::getNumMovingObjects() const
{
  return impl_->scene->movers().size();
}

double
LidarSimulator::groundHeight(double x, double y) const
{
  return impl_->scene->ground().height(x, y);
}

const LidarSimulatorParameters&
LidarSimulator::getParameters() const
{
  return impl_->params;
}

double
LidarSimulator::castRay(const Eigen::Vector3d& origin,
                        const Eigen::Vector3d& direction,
                        double time,
                        bool* dynamic) const
{
  return impl_->caster->castRay(origin, direction, time, dynamic);
}

SimulatedFrame
LidarSimulator::simulateFrame(std::size_t frame) const
{
  return impl_->caster->scan(impl_->sensor_poses.at(frame),
                             getFrameTime(frame),
                             impl_->params.seed,
                             frame,
                             impl_->sweepOf(frame));
}

} // namespace sim
} // namespace pcl_wgicp
