/*
 * pcl_wgicp — the procedural street: ground plane, road, static objects laid out
 * along the road from a seed, and moving cars and pedestrians that follow it.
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
  double s0 = 0.0;               ///< arc length at t = 0
  double speed = 0.0;            ///< m/s along the centre line, signed
  double lateral = 0.0;          ///< u, metres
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
   */
  StreetScene(const SceneParameters& parameters,
              std::uint64_t seed,
              const GroundPlane& ground,
              std::vector<Eigen::Vector2d> centre_line);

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

  /** \brief Frame on the ground at centre-line arc length s, lateral u, heading along
   * the road (plus extra_yaw). */
  Eigen::Matrix4d roadFrame(double s, double u, double extra_yaw = 0.0) const;

private:
  void build(std::uint64_t seed, const RoadClearance& clearance);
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
};

} // namespace sim
} // namespace pcl_wgicp
