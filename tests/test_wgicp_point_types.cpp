// Every pre-compiled point type of WeightedGeneralizedIterativeClosestPoint
// (PCL_WGICP_INSTANTIATE_ALL in wgicp.h): it recovers a known motion, and types with
// a `weight` field use that field as the registration weight.
#include <pcl_wgicp/wgicp.h>

#include "registration_test_utils.h"
#include "synthetic_scene.h"

#include <gtest/gtest.h>

#include <type_traits>

// This file's own namespace: the unity build compiles several test files together.
namespace test_wgicp_point_types
{

using namespace pcl_wgicp_test;

namespace
{

template <typename PointT, typename ScalarT> struct Config {
  using Point = PointT;
  using Scalar = ScalarT;
};

template <typename PointT>
constexpr bool kHasWeight = pcl::traits::has_field<PointT, pcl::fields::weight>::value;

/** The cloud as PointT; weight field (if any) 0 on the car, 1 elsewhere. */
template <typename PointT>
typename pcl::PointCloud<PointT>::Ptr
convert(const SyntheticScan& scan)
{
  typename pcl::PointCloud<PointT>::Ptr out(new pcl::PointCloud<PointT>);
  for (std::size_t i = 0; i < scan.cloud->size(); ++i) {
    PointT p;
    p.x = (*scan.cloud)[i].x;
    p.y = (*scan.cloud)[i].y;
    p.z = (*scan.cloud)[i].z;
    if constexpr (kHasWeight<PointT>)
      p.weight = scan.is_car[i] ? 0.0f : 1.0f;
    out->push_back(p);
  }
  return out;
}

/** Static scene in the world frame as target; the source seen from a moved
 * sensor, with the car driven 1.5 m further. */
struct Scene {
  SyntheticScan source, target;
  Eigen::Matrix4d motion; ///< target <- source
};

Scene
makeScene()
{
  Scene s;
  s.motion = makePose(4.0, 1.0, -0.5, Eigen::Vector3d(0.6, -0.3, 0.1));
  s.target = makeStreetScan(
      3, Eigen::Matrix4d::Identity(), Eigen::Vector3d::Zero(), 0.01, 600);
  s.source = makeStreetScan(
      4, s.motion.inverse(), Eigen::Vector3d(1.5, 0.0, 0.0), 0.01, 600);
  return s;
}

template <typename PointT, typename Scalar>
Eigen::Matrix4d
alignScene(const Scene& s, bool* converged)
{
  pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<PointT, PointT, Scalar> reg;
  reg.setNumberOfThreads(2);
  reg.setInputSource(convert<PointT>(s.source));
  reg.setInputTarget(convert<PointT>(s.target));
  reg.setTransformationEpsilon(1e-8);
  reg.setRotationEpsilon(1e-8);
  pcl::PointCloud<PointT> out;
  reg.align(out);
  *converged = reg.hasConverged();
  EXPECT_EQ(out.size(), s.source.cloud->size());
  return reg.getFinalTransformation().template cast<double>();
}

/** The same registration with pcl::PointXYZ and explicit weights. */
template <typename Scalar>
Eigen::Matrix4d
alignExplicit(const Scene& s, bool use_weights)
{
  pcl_wgicp::
      WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ, Scalar>
          reg;
  reg.setNumberOfThreads(2);
  reg.setInputSource(s.source.cloud);
  reg.setInputTarget(s.target.cloud);
  reg.setTransformationEpsilon(1e-8);
  reg.setRotationEpsilon(1e-8);
  if (use_weights) {
    auto staticOnly = [](const SyntheticScan& scan) {
      std::vector<float> w(scan.is_car.size());
      for (std::size_t i = 0; i < w.size(); ++i)
        w[i] = scan.is_car[i] ? 0.0f : 1.0f;
      return w;
    };
    reg.setSourceWeights(staticOnly(s.source));
    reg.setTargetWeights(staticOnly(s.target));
  }
  pcl::PointCloud<pcl::PointXYZ> out;
  reg.align(out);
  EXPECT_TRUE(reg.hasConverged());
  return reg.getFinalTransformation().template cast<double>();
}

} // namespace

template <typename C> class WgicpPointTypes : public ::testing::Test
{
};

using PrecompiledTypes = ::testing::Types<Config<pcl::PointXYZ, float>,
                                          Config<pcl::PointXYZ, double>,
                                          Config<pcl::PointXYZI, float>,
                                          Config<pcl::PointXYZI, double>,
                                          Config<pcl_wgicp::PointXYZW, float>,
                                          Config<pcl_wgicp::PointXYZW, double>,
                                          Config<pcl_wgicp::PointXYZIW, float>,
                                          Config<pcl_wgicp::PointXYZIW, double>>;
TYPED_TEST_SUITE(WgicpPointTypes, PrecompiledTypes);

// Each type recovers the sensor motion; with a weight field the moving car is
// ignored, which makes the estimate tighter than without.
TYPED_TEST(WgicpPointTypes, RecoversKnownMotion)
{
  using PointT = typename TypeParam::Point;
  using Scalar = typename TypeParam::Scalar;
  const Scene s = makeScene();
  bool converged = false;
  const Eigen::Matrix4d T = alignScene<PointT, Scalar>(s, &converged);
  ASSERT_TRUE(converged);
  const double tolerance = kHasWeight<PointT> ? 0.01 : 0.05;
  EXPECT_LT(translationError(T, s.motion), tolerance);
  EXPECT_LT(rotationErrorDeg(T, s.motion), 0.1);
}

// A `weight` field acts exactly as explicit weights with the same values; a
// type without one registers as with unit weights.
TYPED_TEST(WgicpPointTypes, WeightFieldIsTheWeight)
{
  using PointT = typename TypeParam::Point;
  using Scalar = typename TypeParam::Scalar;
  const Scene s = makeScene();
  bool converged = false;
  const Eigen::Matrix4d T = alignScene<PointT, Scalar>(s, &converged);
  ASSERT_TRUE(converged);
  const Eigen::Matrix4d same = alignExplicit<Scalar>(s, kHasWeight<PointT>);
  const Eigen::Matrix4d other = alignExplicit<Scalar>(s, !kHasWeight<PointT>);
  EXPECT_LT((T - same).cwiseAbs().maxCoeff(), 1e-6);
  // The car moved: weighting it out changes the pose measurably.
  EXPECT_GT((T - other).cwiseAbs().maxCoeff(), 1e-4);
}

} // namespace test_wgicp_point_types
