#include <pcl_wgicp/sim/primitives.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

namespace pcl_wgicp
{
namespace sim
{

namespace
{

/** The ray meets primitive p at range t, closer than any earlier hit. */
void
recordHit(const Primitive& p, double t, double cos_incidence, Hit& hit)
{
  hit.t = t;
  hit.cos_incidence = cos_incidence;
  hit.albedo = p.albedo;
  hit.dynamic = p.dynamic;
}

} // namespace

void
Primitive::updateRadius()
{
  radius = kind == CYLINDER ? std::hypot(half.x(), half.z()) : half.norm();
}

/** Ray–oriented box (slab test in the box frame). */
void
intersectBox(const Primitive& p,
             const Eigen::Vector3d& o,
             const Eigen::Vector3d& d,
             Hit& hit)
{
  const Eigen::Vector3d lo = p.rotation.transpose() * (o - p.center);
  const Eigen::Vector3d ld = p.rotation.transpose() * d;
  double t_near = -kNoHit, t_far = kNoHit;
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
  if (axis < 0 || t_near <= 1e-9
      || t_near >= hit.t) // behind, inside, or farther than a hit
    return;
  recordHit(p, t_near, std::abs(ld[axis]), hit);
}

/** Ray–finite cylinder (side and both caps). */
void
intersectCylinder(const Primitive& p,
                  const Eigen::Vector3d& o,
                  const Eigen::Vector3d& d,
                  Hit& hit)
{
  const Eigen::Vector3d a = p.rotation.col(2);
  const Eigen::Vector3d oc = o - p.center;
  const double oa = oc.dot(a), da = d.dot(a);
  const Eigen::Vector3d op = oc - oa * a, dp = d - da * a;
  const double r = p.half.x(), h = p.half.z();
  const double A = dp.squaredNorm(), B = 2.0 * op.dot(dp), C = op.squaredNorm() - r * r;
  double best = kNoHit, cos_inc = 1.0;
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
    for (const double cap : { -h, h }) {
      const double t = (cap - oa) / da;
      if (t > 1e-9 && t < best && (op + t * dp).squaredNorm() <= r * r) {
        best = t;
        cos_inc = std::abs(da);
      }
    }
  }
  if (best < hit.t)
    recordHit(p, best, std::min(1.0, cos_inc), hit);
}

/** Ray–ellipsoid canopy: a volume that returns a point after an exponential free path.
 */
void
intersectCanopy(const Primitive& p,
                const Eigen::Vector3d& o,
                const Eigen::Vector3d& d,
                const RayRandom& random,
                Hit& hit)
{
  const Eigen::Vector3d lo
      = (p.rotation.transpose() * (o - p.center)).cwiseQuotient(p.half);
  const Eigen::Vector3d ld = (p.rotation.transpose() * d).cwiseQuotient(p.half);
  const double A = ld.squaredNorm(), B = 2.0 * lo.dot(ld), C = lo.squaredNorm() - 1.0;
  const double disc = B * B - 4.0 * A * C;
  if (disc < 0.0)
    return;
  const double sq = std::sqrt(disc);
  const double t_in = std::max((-B - sq) / (2.0 * A), 0.0),
               t_out = (-B + sq) / (2.0 * A);
  if (t_out <= 0.0 || t_in >= hit.t)
    return;
  const double t = t_in - p.mean_free_path * std::log(random.uniform(7 + p.id));
  if (t < t_out && t < hit.t) // leaves face every way
    recordHit(p, t, 0.3 + 0.7 * random.uniform(1u << 30 | p.id), hit);
}

Eigen::Matrix3d
rotZ(double angle)
{
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

Primitive
boxIn(const Eigen::Matrix4d& frame,
      const Eigen::Vector3d& local_center,
      const Eigen::Vector3d& half,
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

Primitive
cylinderAt(const Eigen::Vector3d& base, double radius, double height, float albedo)
{
  Primitive p;
  p.kind = Primitive::CYLINDER;
  p.center = base + Eigen::Vector3d(0, 0, 0.5 * height);
  p.half = Eigen::Vector3d(radius, radius, 0.5 * height);
  p.albedo = albedo;
  return p;
}

} // namespace sim
} // namespace pcl_wgicp
