/*
 * pcl_wgicp — the procedural street: ground plane, road, static objects laid out
 * along the road from a seed, moving cars and pedestrians that follow it, and
 * optionally dense traffic that moves with the ego car.
 *
 * World: z up, metres. Lateral offsets u are measured from the road centre line,
 * positive to the left of the direction of travel.
 */
#pragma once

#include <pcl_wgicp/sim/primitives.h>
#include <pcl_wgicp/sim/random.h>
#include <pcl_wgicp/sim/road.h>

#include <Eigen/Core>

#include <cstdint>
#include <unordered_map>
#include <vector>

namespace pcl_wgicp
{
namespace sim
{

/** \brief Layout and content of the procedural street. Lateral offsets u are measured
 * from the road centre line, positive to the left of the direction of travel. */
struct SceneParameters {
  double lane_width = 3.25;    ///< metres; two lanes each way
  double parking_width = 2.2;  ///< parking strip between the outer lane and the curb
  double sidewalk_width = 3.5; ///< raised sidewalk behind the curb
  double curb_height = 0.13;   ///< metres
  double ground_slope = 0.02;  ///< rise per metre of the ground plane (0.02 = 2 %)
  double slope_direction_deg
      = 30.0; ///< direction of steepest ascent in the world x-y plane
  double building_fraction = 0.8; ///< fraction of the street front with a façade
  double parked_car_fraction
      = 0.5;                   ///< fraction of the parking strips with a parked car
  double pole_spacing = 30.0;  ///< mean metres between poles, per side
  double tree_spacing = 14.0;  ///< mean metres between trees, per side
  bool vegetation = true;      ///< trees on or off
  bool dynamic_objects = true; ///< moving cars and pedestrians on or off
  double moving_cars_per_100m = 2.0; ///< over all four lanes
  double pedestrians_per_100m = 3.0; ///< over both sidewalks
  /** \brief Dense traffic (default 0: none): this many cars that move with the ego car,
   * directly ahead of and behind it in its lane and beside it in the neighbouring lanes
   * (left and, where the road has one, right), bumper to bumper. They stay nearly fixed
   * in the sensor frame: the case where GICP on raw scans under-estimates the ego
   * motion. With traffic, the other moving cars keep to the oncoming outer lane. */
  int traffic_vehicles = 0;
  double traffic_gap_min = 2.0; ///< bumper-to-bumper gap, metres (also to the ego car)
  double traffic_gap_max = 3.0; ///< metres, >= traffic_gap_min
  /** \brief Amplitude of each traffic car's slow drift along the road relative to the
   * ego, metres (default 0.5; below traffic_gap_min / 2, so no two cars touch). */
  double traffic_drift = 0.5;
  /** \brief Seconds of one drift cycle (default 30: the cars are at most
   * 2π · traffic_drift / traffic_drift_period ≈ 0.1 m/s faster or slower than the ego).
   */
  double traffic_drift_period = 30.0;
};

/** \brief Where the ego car drives along the road, for the traffic that moves with it.
 */
struct EgoTrack {
  /** \brief The ego's position moved onto the road centre line, one per frame; frame i
   * at time i / frame_rate_hz. Empty: no ego (no traffic). */
  std::vector<Eigen::Vector2d> points;
  double frame_rate_hz = 10.0; ///< frames per second
  double lateral = 0.0;        ///< the ego lane's u, metres
};

/** \brief The ground: the plane normal · p = offset. */
struct GroundPlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  Eigen::Matrix3d tilt = Eigen::Matrix3d::Identity(); ///< rotates world z onto normal
  double offset = 0.0;

  GroundPlane() = default;

  /** \brief The plane through (through, 0) rising slope per metre towards the world
   * direction direction_rad (from the x axis). */
  GroundPlane(double slope, double direction_rad, const Eigen::Vector3d& through);

  /** \brief Height of the plane at (x, y). */
  double height(double x, double y) const
  {
    return (offset - normal.x() * x - normal.y() * y) / normal.z();
  }
};

/** \brief A moving object: shapes in its own frame (x forward, z up, origin on the
 * ground) and how it travels along the road. */
struct Mover {
  std::vector<Primitive> shapes; ///< centres and rotations in the object frame
  double s0 = 0.0;               ///< arc length at t = 0 (traffic: offset from the ego)
  double speed = 0.0;            ///< m/s along the centre line, signed
  double lateral = 0.0;          ///< u, metres
  /** \brief Traffic: the arc length at time t is the ego's plus s0 plus
   * drift_amplitude · sin(2π t / drift_period + drift_phase); speed is not used. */
  bool with_ego = false;
  double drift_amplitude = 0.0; ///< metres
  double drift_period = 1.0;    ///< seconds
  double drift_phase = 0.0;     ///< radians
};

/** \brief The street: built once from the parameters and a seed, then read-only. */
class StreetScene
{
public:
  /** \brief Lay out the street.
   * \param[in] parameters layout and content
   * \param[in] seed layout seed (the same seed gives the same street)
   * \param[in] ground the ground plane
   * \param[in] centre_line world x, y of the road centre line, in travel order
   * \param[in] ego where the ego car drives (needed for traffic_vehicles > 0)
   */
  StreetScene(const SceneParameters& parameters,
              std::uint64_t seed,
              const GroundPlane& ground,
              std::vector<Eigen::Vector2d> centre_line,
              const EgoTrack& ego = EgoTrack());

  /** \brief The ground plane. */
  const GroundPlane& ground() const
  {
    return ground_;
  }

  /** \brief The road centre line. */
  const CenterLine& line() const
  {
    return line_;
  }

  /** \brief Every static primitive (world coordinates); id is the index. */
  const std::vector<Primitive>& statics() const
  {
    return statics_;
  }

  /** \brief The moving objects. */
  const std::vector<Mover>& movers() const
  {
    return movers_;
  }

  /** \brief Largest bounding radius of a static primitive. */
  double maxStaticRadius() const
  {
    return max_static_radius_;
  }

  /** \brief Append the static primitives whose centres lie in the grid cells covering
   * the square of half size reach around (x, y), cell by cell. */
  void appendStaticsNear(double x,
                         double y,
                         double reach,
                         std::vector<Primitive>& out) const;

  /** \brief World primitives of the moving objects at time t (those on the road then).
   */
  std::vector<Primitive> placeMovers(double time) const;

  /** \brief Append moving object k's world primitives at time t to out (ids as
   * placeMovers gives them when out holds the objects before k). \return false, and
   * nothing appended, when it is off the road then */
  bool placeMover(std::size_t k, double time, std::vector<Primitive>& out) const;

  /** \brief Arc length of moving object k along the centre line at time t. */
  double moverArcLength(std::size_t k, double time) const;

  /** \brief An upper bound of moving object k's speed along the centre line, m/s. */
  double moverSpeedBound(std::size_t k) const;

  /** \brief The ego's arc length along the centre line at time t: linear between
   * frames, extrapolated with the first and last interval (0 without an ego track). */
  double egoArcLength(double time) const;

  /** \brief Frame on the ground at centre-line arc length s, lateral u, heading along
   * the road (plus extra_yaw). */
  Eigen::Matrix4d roadFrame(double s, double u, double extra_yaw = 0.0) const;

private:
  void build(std::uint64_t seed, const RoadClearance& clearance);
  void buildTraffic(std::uint64_t seed);
  void trackEgo(const EgoTrack& ego);
  void addStatic(Primitive p);
  void addCar(std::vector<Primitive>& out,
              const Eigen::Matrix4d& frame,
              double length,
              LayoutRandom& rnd,
              bool dynamic) const;
  /** Lateral offset of the curb: two lanes and the parking strip. */
  double curb() const;

  SceneParameters params_;
  GroundPlane ground_;
  CenterLine line_;
  std::vector<Primitive> statics_;
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> static_grid_;
  double max_static_radius_ = 0.0;
  std::vector<Mover> movers_;
  std::vector<double> ego_s_;  ///< the ego's arc length at each frame
  double ego_rate_ = 10.0;     ///< frames per second
  double ego_lateral_ = 0.0;   ///< the ego lane's u
  double ego_max_speed_ = 0.0; ///< m/s along the centre line
};

} // namespace sim
} // namespace pcl_wgicp
