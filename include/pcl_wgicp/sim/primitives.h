/*
 * pcl_wgicp — the simulator's shapes and their ray intersections.
 *
 * Boxes (oriented), finite cylinders and tree canopies (ellipsoids that return a
 * point after an exponential free path inside them). Intersections keep the nearest
 * hit in a Hit, so a ray is tested against shapes one after the other.
 */
#pragma once

#include <pcl_wgicp/sim/random.h>

#include <Eigen/Core>

#include <cstdint>
#include <limits>

namespace pcl_wgicp
{
namespace sim
{

/** \brief One shape of the scene, world (or sensor) coordinates, metres. */
struct Primitive {
  enum Kind : std::uint8_t { BOX, CYLINDER, CANOPY };
  Kind kind = BOX;
  bool dynamic = false;        ///< belongs to a moving object
  float albedo = 0.3f;         ///< reflectivity in [0, 1]
  float mean_free_path = 1.0f; ///< canopy only, metres
  std::uint32_t id = 0;        ///< stable identity, seeds canopy scattering
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  /** \brief Columns: the local axes (cylinder: its axis is z). */
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  /** \brief Box half sizes; cylinder (r, r, h/2); canopy radii. */
  Eigen::Vector3d half = Eigen::Vector3d::Ones();
  double radius = 1.0; ///< bounding sphere, see updateRadius()

  /** \brief Recompute the bounding sphere from kind and half. */
  void updateRadius();
};

/** \brief The range of a ray that hits nothing (and the bound of an unbounded slab). */
constexpr double kNoHit = std::numeric_limits<double>::infinity();

/** \brief The nearest hit along a ray so far. */
struct Hit {
  double t = kNoHit; ///< range, metres
  double cos_incidence = 1.0;
  float albedo = 0.0f;
  bool dynamic = false;
};

/** \brief Ray (origin o, unit direction d) against an oriented box (slab test). */
void intersectBox(const Primitive& p,
                  const Eigen::Vector3d& o,
                  const Eigen::Vector3d& d,
                  Hit& hit);

/** \brief Ray against a finite cylinder (side and both caps). */
void intersectCylinder(const Primitive& p,
                       const Eigen::Vector3d& o,
                       const Eigen::Vector3d& d,
                       Hit& hit);

/** \brief Ray against a canopy: a hit after an exponential free path inside the
 * ellipsoid, drawn from the ray's random numbers. */
void intersectCanopy(const Primitive& p,
                     const Eigen::Vector3d& o,
                     const Eigen::Vector3d& d,
                     const RayRandom& random,
                     Hit& hit);

/** \brief Rotation about z by angle (radians). */
Eigen::Matrix3d rotZ(double angle);

/** \brief A box given in a local frame: centre (along, lateral, up) and half sizes. */
Primitive boxIn(const Eigen::Matrix4d& frame,
                const Eigen::Vector3d& local_center,
                const Eigen::Vector3d& half,
                float albedo);

/** \brief An upright cylinder standing on base. */
Primitive
cylinderAt(const Eigen::Vector3d& base, double radius, double height, float albedo);

} // namespace sim
} // namespace pcl_wgicp
