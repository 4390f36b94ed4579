// Pins the registration results: the poses on the outdoor pair and on
// kitti_raw_0005_even frame pairs must stay what the library computed before the
// registration core was split out of the PCL class (bit-for-bit up to 1e-9). A
// refactoring that changes the order of floating-point operations shows up here.
//
// The expected matrices were printed by this test itself, built against the code before
// the registration core was split out (commit 48a2fac), with
//   PCL_WGICP_PRINT_POSES=1 ./build/tests/test_wgicp_regression
// (each matrix row-major, %.17g). Re-record them only for an intended change of
// results.
#include <pcl_wgicp/wgicp.h>

#include "registration_test_utils.h"
#include "test_data.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

// This file's own namespace: the unity build compiles several test files together.
namespace test_wgicp_regression
{

using namespace pcl_wgicp_test;
using PointT = pcl::PointXYZ;
using Cloud = pcl::PointCloud<PointT>;

namespace
{

/** The registration settings of one pinned case. */
struct Case {
  int soft = 1;         ///< k_d
  double rejection = 0; ///< rejection ratio (with the synthetic weights below)
  int threads = 2;
};

/** Deterministic weights in [0.05, 1] that differ from point to point. */
std::vector<float>
syntheticWeights(const Cloud& cloud)
{
  std::vector<float> w(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i)
    w[i] = 0.05f
           + 0.95f
                 * static_cast<float>(0.5
                                      + 0.5 * std::sin(0.37 * static_cast<double>(i)));
  return w;
}

template <typename Scalar>
Eigen::Matrix4d
registerPair(const Cloud::Ptr& source, const Cloud::Ptr& target, const Case& c)
{
  pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<PointT, PointT, Scalar> reg;
  reg.setNumberOfThreads(c.threads);
  reg.setInputSource(source);
  reg.setInputTarget(target);
  reg.setSoftCorrespondences(c.soft);
  if (c.rejection > 0) {
    reg.setRejectionRatio(c.rejection);
    reg.setSourceWeights(syntheticWeights(*source));
    reg.setTargetWeights(syntheticWeights(*target));
  }
  Cloud out;
  reg.align(out);
  EXPECT_TRUE(reg.hasConverged());
  return reg.getFinalTransformation().template cast<double>();
}

/** Compare with the pinned pose, or print it (PCL_WGICP_PRINT_POSES=1) for recording.
 */
void
expectPose(const char* name,
           const Eigen::Matrix4d& actual,
           const double (&expected)[16])
{
  if (std::getenv("PCL_WGICP_PRINT_POSES")) {
    std::printf("// %s\n{", name);
    for (int k = 0; k < 16; ++k)
      std::printf("%.17g%s", actual(k / 4, k % 4), k == 15 ? "}\n" : ", ");
  }
  for (int k = 0; k < 16; ++k)
    EXPECT_NEAR(actual(k / 4, k % 4), expected[k], 1e-9) << name << " entry " << k;
}

Cloud::Ptr
kittiFrame(int index, float leaf)
{
  char name[64];
  std::snprintf(name, sizeof(name), "kitti_raw_0005_even/pcd/%010d.pcd", index);
  return voxelize<PointT>(loadPcd<PointT>(dataPath(name)), leaf);
}

} // namespace

TEST(WgicpRegression, OutdoorPair)
{
  PCL_WGICP_REQUIRE_DATA("outdoor_pair/251371071.pcd");
  const Cloud::Ptr src = voxelize<PointT>(
      loadPcd<PointT>(dataPath("outdoor_pair/251371071.pcd")), 0.25f);
  const Cloud::Ptr tgt = voxelize<PointT>(
      loadPcd<PointT>(dataPath("outdoor_pair/251370668.pcd")), 0.25f);
  ASSERT_GT(src->size(), 1000u);

  static const double hard_float[16] = { 0.99989718198776245,
                                         0.013906628824770451,
                                         -0.0034916761796921492,
                                         0.49141073226928711,
                                         -0.01395146269351244,
                                         0.99981606006622314,
                                         -0.013161937706172466,
                                         0.12812831997871399,
                                         0.0033079958520829678,
                                         0.013209298253059387,
                                         0.99990725517272949,
                                         -0.025960525497794151,
                                         0,
                                         0,
                                         0,
                                         1 };
  static const double hard_double[16] = { 0.99989720164615659,
                                          0.013906629241637641,
                                          -0.0034916762909543578,
                                          0.49141073075920499,
                                          -0.013951462433712151,
                                          0.99981604313013472,
                                          -0.013161937378715259,
                                          0.12812832287820011,
                                          0.0033079957898858462,
                                          0.01320929834382327,
                                          0.9999072815021991,
                                          -0.025960526385833051,
                                          0,
                                          0,
                                          0,
                                          1 };
  static const double soft_rejection_double[16] = { 0.9999003283475475,
                                                    0.013593167654223783,
                                                    -0.0038156472047134035,
                                                    0.49278682599839452,
                                                    -0.013643438237339815,
                                                    0.99981614459257495,
                                                    -0.013473440729934802,
                                                    0.12629739459273531,
                                                    0.0036317989386207396,
                                                    0.013524156356806013,
                                                    0.99990194880863503,
                                                    -0.0278428334041474,
                                                    0,
                                                    0,
                                                    0,
                                                    1 };
  expectPose("outdoor hard float", registerPair<float>(src, tgt, Case{}), hard_float);
  expectPose(
      "outdoor hard double", registerPair<double>(src, tgt, Case{}), hard_double);
  expectPose("outdoor soft k_d=3 rejection 0.2 double",
             registerPair<double>(src, tgt, Case{ 3, 0.2, 2 }),
             soft_rejection_double);
  // Any thread count gives the same pose.
  expectPose("outdoor hard double 1 thread",
             registerPair<double>(src, tgt, Case{ 1, 0, 1 }),
             hard_double);
}

TEST(WgicpRegression, KittiFramePairs)
{
  PCL_WGICP_REQUIRE_DATA("kitti_raw_0005_even/pcd/0000000000.pcd");
  static const double expected[3][16] = { { 0.99952552899775526,
                                            -0.027814594101911148,
                                            0.013231222041198797,
                                            0.68442475159584248,
                                            0.02782025535130098,
                                            0.9996129120165127,
                                            -0.00024397142478368156,
                                            0.027086707042928222,
                                            -0.013219314427986973,
                                            0.00061195164321315766,
                                            0.99991243378669936,
                                            -0.0067869565484116982,
                                            0,
                                            0,
                                            0,
                                            1 },
                                          { 0.99968225853543857,
                                            -0.024591803289254598,
                                            0.0055340022106223265,
                                            0.65574187648485516,
                                            0.024588820952224037,
                                            0.99969746536907433,
                                            0.00060631578234784662,
                                            0.018040819346853688,
                                            -0.0055472383817566622,
                                            -0.0004700485411769723,
                                            0.99998450348028134,
                                            0.00074809745370220697,
                                            0,
                                            0,
                                            0,
                                            1 },
                                          { 0.99994399912493359,
                                            -0.010557289623621019,
                                            0.0007363761524306245,
                                            0.80264818706551921,
                                            0.010556620811432009,
                                            0.99994386661555157,
                                            0.00090629740359445324,
                                            0.024633997981940343,
                                            -0.0007459028613198439,
                                            -0.0008984730063309902,
                                            0.99999931818735677,
                                            0.0082259287775361574,
                                            0,
                                            0,
                                            0,
                                            1 } };
  const int frames[3][2] = { { 2, 0 }, { 22, 20 }, { 62, 60 } };
  for (int p = 0; p < 3; ++p) {
    const Cloud::Ptr src = kittiFrame(frames[p][0], 0.5f);
    const Cloud::Ptr tgt = kittiFrame(frames[p][1], 0.5f);
    ASSERT_GT(src->size(), 1000u);
    const std::string name = "kitti " + std::to_string(frames[p][0]) + " -> "
                             + std::to_string(frames[p][1]);
    expectPose(name.c_str(), registerPair<double>(src, tgt, Case{}), expected[p]);
  }
}

} // namespace test_wgicp_regression
