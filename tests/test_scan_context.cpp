// Tests for pcl_wgicp/mapping/scan_context.h: yaw invariance and recovery, place
// discrimination, the keyframe database, bad input.
#include <pcl_wgicp/mapping/scan_context.h>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_scan_context
{

using pcl_wgicp::mapping::ScanContext;
using pcl_wgicp::mapping::ScanContextDatabase;
using pcl_wgicp::mapping::ScanContextParameters;
using Points = std::vector<Eigen::Vector3f>;

namespace
{

constexpr double kPi = 3.14159265358979323846;
constexpr double kSector = 2.0 * kPi / 60.0; // default sector width, radians

double
degToRad(double degrees)
{
  return degrees * kPi / 180.0;
}

/** Deterministic uniform numbers in [0, 1) (no <random> distributions: portable). */
class Uniform
{
public:
  explicit Uniform(std::uint64_t seed) : state_(seed) {}
  double operator()()
  {
    state_ += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return static_cast<double>(z >> 11) * 0x1.0p-53;
  }
  double operator()(double lo, double hi)
  {
    return lo + (hi - lo) * (*this)();
  }

private:
  std::uint64_t state_;
};

constexpr double kGroundZ = -1.8; // sensor 1.8 m above flat ground

/** Top face of a box (tallest surface per bin), centre c, half sizes (a, b), heading
 * phi, top at height h above the ground; sampled on a 0.15 m grid. */
void
addBox(Points& cloud, double cx, double cy, double a, double b, double phi, double h)
{
  const double step = 0.15, c = std::cos(phi), s = std::sin(phi);
  for (double u = -a; u <= a; u += step)
    for (double v = -b; v <= b; v += step)
      cloud.emplace_back(static_cast<float>(cx + c * u - s * v),
                         static_cast<float>(cy + s * u + c * v),
                         static_cast<float>(kGroundZ + h));
}

/** A street-like scene from a seed: ground grid to 75 m (unless ground is false),
 * boxes (buildings, cars), walls and poles at random azimuths and ranges. Same seed,
 * same scene. */
Points
makeScene(std::uint64_t seed, bool ground = true)
{
  Points cloud;
  const double g = 0.4;
  for (double x = -75.0; ground && x <= 75.0; x += g)
    for (double y = -75.0; y <= 75.0; y += g) {
      const double r = std::hypot(x, y);
      if (r > 2.5 && r < 75.0)
        cloud.emplace_back(
            static_cast<float>(x), static_cast<float>(y), static_cast<float>(kGroundZ));
    }
  Uniform u(seed);
  const auto place = [&](double r_lo, double r_hi, double& x, double& y) {
    const double r = u(r_lo, r_hi), a = u(0.0, 2.0 * kPi);
    x = r * std::cos(a);
    y = r * std::sin(a);
  };
  double x, y;
  for (int i = 0; i < 30; ++i) { // buildings and cars
    place(6.0, 65.0, x, y);
    addBox(cloud, x, y, u(0.8, 4.0), u(0.8, 4.0), u(0.0, kPi), u(1.0, 12.0));
  }
  for (int i = 0; i < 10; ++i) { // walls
    place(8.0, 60.0, x, y);
    addBox(cloud, x, y, u(4.0, 10.0), 0.2, u(0.0, kPi), u(1.5, 4.0));
  }
  for (int i = 0; i < 20; ++i) { // poles
    place(4.0, 50.0, x, y);
    addBox(cloud, x, y, 0.2, 0.2, 0.0, u(4.0, 9.0));
  }
  return cloud;
}

/** The scan of a sensor at (t, yaw psi) in the scene's frame: q = R_z(psi)^T (p - t).
 */
Points
seenFrom(const Points& scene, double psi, const Eigen::Vector3f& t = { 0, 0, 0 })
{
  const Eigen::Matrix3f Rt
      = Eigen::AngleAxisf(static_cast<float>(psi), Eigen::Vector3f::UnitZ())
            .toRotationMatrix()
            .transpose();
  Points out;
  out.reserve(scene.size());
  for (const auto& p : scene)
    out.push_back(Rt * (p - t));
  return out;
}

/** a - b wrapped to (-pi, pi]. */
double
angleDiff(double a, double b)
{
  double d = std::fmod(a - b, 2.0 * kPi);
  if (d > kPi)
    d -= 2.0 * kPi;
  if (d <= -kPi)
    d += 2.0 * kPi;
  return d;
}

} // namespace

TEST(ScanContext, DescriptorShapeAndRanges)
{
  const ScanContext sc(makeScene(1));
  ASSERT_FALSE(sc.empty());
  ASSERT_EQ(sc.matrix().rows(), 20);
  ASSERT_EQ(sc.matrix().cols(), 60);
  ASSERT_EQ(sc.ringKey().size(), 20);
  // Every bin is ground (0.2) or the top of an object, never negative.
  EXPECT_GE(sc.matrix().minCoeff(), 0.0f);
  EXPECT_NEAR(sc.matrix().maxCoeff(), kGroundZ + 2.0 + 12.0, 0.5 + 1e-3);
  // The ground reaches every bin up to 75 m (ring 18 ends at 76 m).
  for (int r = 0; r < 18; ++r)
    EXPECT_FLOAT_EQ(sc.ringKey()[r], 1.0f) << "ring " << r;
  EXPECT_FLOAT_EQ(sc.ringKey()[19], 0.0f);
}

TEST(ScanContext, BinsPointsByRangeAzimuthAndHeight)
{
  ScanContextParameters p;
  p.rings = 4;
  p.sectors = 4; // 90 degree sectors from +x, counter-clockwise
  p.max_radius = 8.0;
  p.height_offset = 1.0;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Points points = { { 1.0f, 0.5f, 0.5f },   // ring 0, sector 0: 1.5
                          { 1.5f, 0.1f, 2.0f },   // same bin, higher: 3.0
                          { -3.0f, 0.1f, 0.0f },  // ring 1, sector 1: 1.0
                          { 0.1f, -7.0f, -3.0f }, // ring 3, sector 3: below 0 -> 0
                          { -5.0f, -0.1f, 1.0f }, // ring 2, sector 2: 2.0
                          { 9.0f, 0.0f, 5.0f },   // beyond max_radius: ignored
                          { nan, 0.0f, 1.0f } };  // non-finite: skipped
  const ScanContext sc(points, p);
  Eigen::MatrixXf expected = Eigen::MatrixXf::Zero(4, 4);
  expected(0, 0) = 3.0f;
  expected(1, 1) = 1.0f;
  expected(2, 2) = 2.0f;
  EXPECT_TRUE(sc.matrix().isApprox(expected)) << sc.matrix();
  EXPECT_FLOAT_EQ(sc.ringKey()[0], 0.25f);
  EXPECT_FLOAT_EQ(sc.ringKey()[3], 0.0f);
}

TEST(ScanContext, YawedSceneMatchesAndRecoversYaw)
{
  const Points scene = makeScene(7);
  const ScanContext reference(scene);
  // Whole-sector yaws only resample the ground; a yaw off the 6 degree grid moves
  // object edges across sector borders, which costs ~0.35 per sector of offset here
  // (0.17 sector at 37 degrees, the worst case half a sector at 3 and -177 degrees).
  const struct {
    double degrees, max_distance;
  } cases[] = { { 0.0, 0.01 }, { 90.0, 0.01 }, { 180.0, 0.01 }, { -120.0, 0.01 },
                { 37.0, 0.1 }, { 3.0, 0.25 },  { -177.0, 0.25 } };
  for (const auto& c : cases) {
    const double psi = degToRad(c.degrees);
    const ScanContext yawed(seenFrom(scene, psi));
    const ScanContext::Match m = yawed.compare(reference);
    EXPECT_LT(m.distance, c.max_distance) << c.degrees << " deg";
    // Sign: T_reference_yawed = R_z(yaw), so yaw == psi (within one sector).
    EXPECT_LE(std::abs(angleDiff(m.yaw, psi)), kSector + 1e-9)
        << c.degrees << " deg, got " << m.yaw * 180.0 / kPi;
    EXPECT_GT(m.yaw, -kPi);
    EXPECT_LE(m.yaw, kPi);
    EXPECT_NEAR(angleDiff(m.yaw, m.shift * kSector), 0.0, 1e-9);
    // The other way round gives the inverse rotation.
    const ScanContext::Match back = reference.compare(yawed);
    EXPECT_NEAR(back.distance, m.distance, 1e-6);
    EXPECT_LE(std::abs(angleDiff(back.yaw, -psi)), kSector + 1e-9)
        << c.degrees << " deg";
  }
}

TEST(ScanContext, MultipleOfSectorIsExact)
{
  const Points scene = makeScene(7);
  const ScanContext reference(scene);
  // 30 degrees = 5 sectors; the ground grid is resampled, so allow tiny differences.
  const ScanContext::Match m
      = ScanContext(seenFrom(scene, degToRad(30.0))).compare(reference);
  EXPECT_EQ(m.shift, 5);
  EXPECT_NEAR(m.yaw, degToRad(30.0), 1e-9);
  EXPECT_LT(m.distance, 0.01);
}

TEST(ScanContext, EmptyColumnsAreLeftOut)
{
  // Three objects in different rings and no ground: most columns are empty and must
  // not count as mismatches, so the yawed scan still matches exactly. (Objects in
  // different rings keep the wrong shifts at distance ~1: with one overlapping column
  // pair that happens to agree, a wrong shift would score ~0 too.)
  Points sparse;
  addBox(sparse, 10.0, 3.0, 1.0, 1.0, 0.3, 5.0);   // ring 2
  addBox(sparse, -24.0, 18.0, 1.5, 0.5, 1.0, 3.0); // ring 7
  addBox(sparse, 10.0, -54.0, 0.3, 0.3, 0.0, 8.0); // ring 13
  const ScanContext reference(sparse);
  const ScanContext::Match m
      = ScanContext(seenFrom(sparse, degToRad(-48.0))).compare(reference);
  EXPECT_LT(m.distance, 0.01);
  EXPECT_EQ(m.shift, 52); // -8 sectors
  EXPECT_NEAR(m.yaw, degToRad(-48.0), 1e-9);
}

TEST(ScanContext, DifferentPlaceIsFar)
{
  const Points scene = makeScene(7);
  const ScanContext reference(scene);
  double worst_true = 0.0;
  for (const double deg : { 0.0, 37.0, 90.0, 180.0, -120.0 })
    worst_true = std::max(
        worst_true,
        ScanContext(seenFrom(scene, degToRad(deg))).compare(reference).distance);
  for (const std::uint64_t seed : { 8u, 9u, 10u }) {
    const double other = ScanContext(makeScene(seed)).compare(reference).distance;
    EXPECT_GT(other, 0.4) << "seed " << seed;
    EXPECT_GT(other, 4.0 * worst_true) << "seed " << seed;
  }
}

TEST(ScanContext, SmallTranslationStillMatches)
{
  const Points scene = makeScene(7);
  const ScanContext reference(scene);
  const double far = ScanContext(makeScene(8)).compare(reference).distance;
  const Eigen::Vector3f t(0.4f, -0.3f, 0.0f); // 0.5 m
  for (const double deg : { 0.0, 37.0, -120.0 }) {
    const double psi = degToRad(deg);
    const ScanContext::Match m
        = ScanContext(seenFrom(scene, psi, t)).compare(reference);
    EXPECT_LT(m.distance, 0.15) << deg << " deg";
    EXPECT_LT(m.distance, 0.5 * far) << deg << " deg";
    EXPECT_LE(std::abs(angleDiff(m.yaw, psi)), kSector + 1e-9) << deg << " deg";
  }
}

TEST(ScanContext, EmptyInput)
{
  const ScanContext none;
  EXPECT_TRUE(none.empty());
  EXPECT_EQ(none.matrix().size(), 0);

  const float nan = std::numeric_limits<float>::quiet_NaN();
  const ScanContext empty(Points{});
  EXPECT_TRUE(empty.empty());
  EXPECT_EQ(empty.matrix().rows(), 20);
  EXPECT_EQ(empty.matrix().cols(), 60);
  EXPECT_TRUE(ScanContext(Points{ { nan, 0.f, 0.f }, { 100.f, 0.f, 1.f } }).empty());

  const ScanContext full(makeScene(1));
  EXPECT_EQ(empty.compare(full).distance, 1.0);
  EXPECT_EQ(full.compare(empty).distance, 1.0);
  EXPECT_EQ(none.compare(full).distance, 1.0);
  EXPECT_EQ(empty.compare(empty).distance, 1.0);
  EXPECT_EQ(full.compare(empty).shift, 0);
  EXPECT_EQ(full.compare(empty).yaw, 0.0);
}

TEST(ScanContext, BadParametersThrow)
{
  const Points points = { { 1.f, 0.f, 0.f } };
  const auto with = [&](int rings, int sectors, double radius, double offset) {
    ScanContextParameters p;
    p.rings = rings;
    p.sectors = sectors;
    p.max_radius = radius;
    p.height_offset = offset;
    return p;
  };
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ScanContext(points, with(0, 60, 80, 2)), std::invalid_argument);
  EXPECT_THROW(ScanContext(points, with(20, 0, 80, 2)), std::invalid_argument);
  EXPECT_THROW(ScanContext(points, with(-1, 60, 80, 2)), std::invalid_argument);
  EXPECT_THROW(ScanContext(points, with(20, 60, 0, 2)), std::invalid_argument);
  EXPECT_THROW(ScanContext(points, with(20, 60, -5, 2)), std::invalid_argument);
  EXPECT_THROW(ScanContext(points, with(20, 60, nan, 2)), std::invalid_argument);
  EXPECT_THROW(ScanContext(points, with(20, 60, inf, 2)), std::invalid_argument);
  EXPECT_THROW(ScanContext(points, with(20, 60, 80, nan)), std::invalid_argument);
  EXPECT_THROW(ScanContextDatabase(with(0, 60, 80, 2)), std::invalid_argument);
  EXPECT_NO_THROW(ScanContext(points, with(1, 1, 1, 0)));

  // Descriptors of different sizes cannot be compared or stored together.
  const ScanContext a(points), b(points, with(10, 60, 80, 2));
  EXPECT_THROW(a.compare(b), std::invalid_argument);
  ScanContextDatabase db;
  EXPECT_THROW(db.add(0, b), std::invalid_argument);
  db.add(3, a);
  EXPECT_THROW(db.add(3, a), std::invalid_argument); // ids must increase
  EXPECT_THROW(db.add(2, a), std::invalid_argument);
  EXPECT_THROW(db.query(b, 10, 1.0), std::invalid_argument);
  EXPECT_EQ(db.size(), 1u);
}

TEST(ScanContextDatabase, FindsThePlaceAndRespectsLimits)
{
  // Keyframes 0, 10, 20, ... are five different places; keyframe 50 revisits 20.
  ScanContextDatabase db;
  const std::uint64_t seeds[] = { 11, 12, 13, 14, 15 };
  for (std::size_t i = 0; i < 5; ++i)
    db.add(10 * i, ScanContext(makeScene(seeds[i])));
  db.add(45, ScanContext()); // an empty keyframe never matches
  EXPECT_EQ(db.size(), 6u);

  const double psi = degToRad(-73.0);
  const ScanContext revisit(seenFrom(makeScene(13), psi, { 0.3f, 0.4f, 0.0f }));

  auto found = db.query(revisit, 100, 0.3, 3);
  ASSERT_EQ(found.size(), 1u); // the other places are farther than 0.3
  EXPECT_EQ(found[0].id, 20u);
  EXPECT_LT(found[0].match.distance, 0.2);
  EXPECT_LE(std::abs(angleDiff(found[0].match.yaw, psi)), kSector + 1e-9);
  const double true_distance = found[0].match.distance;

  // All places, best first.
  found = db.query(revisit, 100, 1.0, 10);
  ASSERT_EQ(found.size(), 5u);
  EXPECT_EQ(found[0].id, 20u);
  for (std::size_t i = 1; i < found.size(); ++i) {
    EXPECT_LE(found[i - 1].match.distance, found[i].match.distance);
    EXPECT_GT(found[i].match.distance, 0.4);
  }
  EXPECT_EQ(db.query(revisit, 100, 1.0, 2).size(), 2u); // count

  // max_id excludes the place (id 20 is not < 20) and everything after it.
  found = db.query(revisit, 20, 1.0, 10);
  ASSERT_EQ(found.size(), 2u);
  for (const auto& c : found)
    EXPECT_LT(c.id, 20u);
  EXPECT_TRUE(db.query(revisit, 20, 0.3, 10).empty());
  EXPECT_EQ(db.query(revisit, 21, 0.3, 10).size(), 1u);
  // max_distance just below the true match's distance rejects it, at it accepts it.
  EXPECT_TRUE(db.query(revisit, 100, 0.99 * true_distance, 10).empty());
  EXPECT_EQ(db.query(revisit, 100, true_distance, 10).size(), 1u);
  EXPECT_TRUE(db.query(revisit, 0, 1.0, 10).empty());

  EXPECT_TRUE(db.query(ScanContext(Points{}), 100, 1.0, 10).empty());
  EXPECT_TRUE(db.query(revisit, 100, 1.0, 0).empty());
  EXPECT_TRUE(ScanContextDatabase().query(revisit, 100, 1.0).empty());
}

TEST(ScanContextDatabase, PreselectsByRingKey)
{
  // Without ground the ring keys tell the places apart, so one ring-key neighbour is
  // enough; it must be the true place and the only one compared.
  ScanContextDatabase db;
  for (std::size_t i = 0; i < 8; ++i)
    db.add(i, ScanContext(makeScene(100 + i, false)));
  const ScanContext revisit(
      seenFrom(makeScene(105, false), degToRad(139.0), { -0.3f, 0.4f, 0.0f }));
  const auto one = db.query(revisit, 100, 1.0, 1, 1);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].id, 5u);
  EXPECT_LT(one[0].match.distance, 0.2);
  // preselect below count is raised to count.
  EXPECT_EQ(db.query(revisit, 100, 1.0, 4, 1).size(), 4u);

  // A mirror image (y -> -y) of the query has exactly its ring key but is another
  // place: with preselect = 1 it is the only entry compared, with 2 the true place
  // wins again.
  const Points scan
      = seenFrom(makeScene(105, false), degToRad(139.0), { -0.3f, 0.4f, 0.0f });
  Points mirrored = scan;
  for (auto& p : mirrored)
    p.y() = -p.y();
  ScanContextDatabase two;
  two.add(0, ScanContext(makeScene(105, false)));
  two.add(1, ScanContext(mirrored));
  ASSERT_FLOAT_EQ((ScanContext(mirrored).ringKey() - revisit.ringKey()).norm(), 0.0f);
  const auto only_mirror = two.query(revisit, 100, 1.0, 1, 1);
  ASSERT_EQ(only_mirror.size(), 1u);
  EXPECT_EQ(only_mirror[0].id, 1u);
  EXPECT_GT(only_mirror[0].match.distance, 0.3);
  const auto both = two.query(revisit, 100, 1.0, 1, 2);
  ASSERT_EQ(both.size(), 1u);
  EXPECT_EQ(both[0].id, 0u);
}

} // namespace test_scan_context
