// Several registration and weight-estimation objects used from different threads at
// once give bit-identical results to the same objects used one after another. The
// threads share their read-only inputs (one target cloud, one model file), as an
// application would. The sanitizer stage runs this test under ThreadSanitizer.
#include "registration_test_utils.h"
#include "synthetic_scene.h"

#include <pcl_wgicp/model_path.h>
#include <pcl_wgicp/point_weight_estimation.h>
#include <pcl_wgicp/wgicp.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <functional>
#include <thread>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_concurrency
{

namespace
{

using Cloud = pcl::PointCloud<pcl::PointXYZ>;
using pcl_wgicp_test::makePose;

constexpr int kJobs = 4;

/** Run job(0) ... job(n-1) one after another, or each in its own std::thread at once.
 */
void
runJobs(int n, bool concurrent, const std::function<void(int)>& job)
{
  if (!concurrent) {
    for (int i = 0; i < n; ++i)
      job(i);
    return;
  }
  std::vector<std::thread> threads;
  for (int i = 0; i < n; ++i)
    threads.emplace_back(job, i);
  for (std::thread& t : threads)
    t.join();
}

template <typename Matrix>
bool
bitIdentical(const Matrix& a, const Matrix& b)
{
  return a.size() == b.size()
         && std::memcmp(a.data(), b.data(), sizeof(typename Matrix::Scalar) * a.size())
                == 0;
}

Cloud::Ptr
scan(unsigned seed, const Eigen::Matrix4d& sensor_from_world)
{
  return pcl_wgicp_test::makeStreetScan(
             seed, sensor_from_world, Eigen::Vector3d::Zero(), 0.01, 400)
      .cloud;
}

struct RegistrationResult {
  Eigen::Matrix4f pose;
  Eigen::Matrix<double, 6, 6> hessian;
  bool converged = false;
  int active = 0;
};

std::vector<RegistrationResult>
registerAll(bool concurrent, unsigned threads_per_object)
{
  const Cloud::ConstPtr target
      = scan(11, Eigen::Matrix4d::Identity()); // shared by all jobs
  std::vector<Cloud::ConstPtr> sources;
  for (int i = 0; i < kJobs; ++i)
    sources.push_back(
        scan(20 + i,
             makePose(1.0 + i, 0.2 * i, -0.3, Eigen::Vector3d(0.1 * i, -0.2, 0.05))));
  std::vector<RegistrationResult> results(kJobs);
  runJobs(kJobs, concurrent, [&](int i) {
    pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>
        reg;
    reg.setNumberOfThreads(threads_per_object);
    reg.setInputSource(sources[i]);
    reg.setInputTarget(target);
    reg.setMaxCorrespondenceDistance(1.0);
    if (i % 2 == 1) { // half of them with weights and rejection
      std::vector<float> w(sources[i]->size());
      for (std::size_t k = 0; k < w.size(); ++k)
        w[k] = 0.2f + 0.8f * static_cast<float>((k * 37) % 100) / 100.0f;
      reg.setSourceWeights(w);
      reg.setRejectionRatio(0.1);
    }
    Cloud out;
    reg.align(out);
    results[i] = { reg.getFinalTransformation(),
                   reg.getFinalHessian(),
                   reg.hasConverged(),
                   static_cast<int>(reg.getActiveSourceIndices().size()) };
  });
  return results;
}

TEST(Concurrency, RegistrationsInThreadsMatchSequentialBitForBit)
{
  for (const unsigned threads : { 1u, 2u }) {
    const auto sequential = registerAll(false, threads);
    const auto concurrent = registerAll(true, threads);
    for (int i = 0; i < kJobs; ++i) {
      SCOPED_TRACE("job " + std::to_string(i) + ", " + std::to_string(threads)
                   + " thread(s)");
      EXPECT_TRUE(sequential[i].converged);
      EXPECT_EQ(sequential[i].converged, concurrent[i].converged);
      EXPECT_EQ(sequential[i].active, concurrent[i].active);
      EXPECT_TRUE(bitIdentical(sequential[i].pose, concurrent[i].pose))
          << sequential[i].pose << "\nvs\n"
          << concurrent[i].pose;
      EXPECT_TRUE(bitIdentical(sequential[i].hessian, concurrent[i].hessian));
    }
    // The jobs differ, so identical results would mean a shared state.
    EXPECT_FALSE(bitIdentical(sequential[0].pose, sequential[1].pose));
  }
}

std::vector<pcl::PointCloud<pcl_wgicp::PointWeight>>
estimateAll(bool concurrent)
{
  const std::string model = pcl_wgicp::resolveModelPath();
  std::vector<Cloud::ConstPtr> clouds;
  for (int i = 0; i < kJobs; ++i)
    clouds.push_back(
        scan(40 + i, makePose(5.0 * i, 0.0, 0.0, Eigen::Vector3d::Zero())));
  std::vector<pcl::PointCloud<pcl_wgicp::PointWeight>> results(kJobs);
  runJobs(kJobs, concurrent, [&](int i) {
    pcl_wgicp::PointWeightEstimation<pcl::PointXYZ> est;
    est.setModel(model); // every thread reads the same model file at once
    est.setNumberOfThreads(1 + i % 2);
    est.setInputCloud(clouds[i]);
    est.compute(results[i]);
  });
  return results;
}

TEST(Concurrency, WeightEstimatorsInThreadsMatchSequentialBitForBit)
{
  const auto sequential = estimateAll(false);
  const auto concurrent = estimateAll(true);
  for (int i = 0; i < kJobs; ++i) {
    SCOPED_TRACE("job " + std::to_string(i));
    ASSERT_EQ(sequential[i].size(), concurrent[i].size());
    ASSERT_GT(sequential[i].size(), 0u);
    std::size_t differing = 0;
    for (std::size_t k = 0; k < sequential[i].size(); ++k)
      differing += std::memcmp(&sequential[i][k].weight,
                               &concurrent[i][k].weight,
                               sizeof(float))
                   != 0;
    EXPECT_EQ(differing, 0u);
  }
  // Different clouds give different weights (no shared output buffer).
  bool any_difference = false;
  for (std::size_t k = 0; k < std::min(sequential[0].size(), sequential[1].size()); ++k)
    any_difference
        = any_difference || sequential[0][k].weight != sequential[1][k].weight;
  EXPECT_TRUE(any_difference);
}

} // namespace

} // namespace test_concurrency
