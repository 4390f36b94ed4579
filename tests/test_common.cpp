// The small shared helpers: thread count, parallel loop, spare buffers, angle
// conversion, voxel downsampling.
#include <pcl_wgicp/common/console_level.h>
#include <pcl_wgicp/common/parallel.h>
#include <pcl_wgicp/common/spare_buffers.h>
#include <pcl_wgicp/common/threads.h>
#include <pcl_wgicp/common/voxel_centroids.h>
#include <pcl_wgicp/common/voxel_downsample.h>
#include <pcl_wgicp/core/angles.h>

#include <pcl/point_types.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <limits>
#include <thread>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_common
{

using namespace pcl_wgicp;

TEST(Common, ThreadCountKeepsPositiveRequests)
{
  EXPECT_EQ(common::resolveThreadCount(3), 3);
  EXPECT_EQ(common::resolveThreadCount(1), 1);
  EXPECT_GE(common::resolveThreadCount(0), 1);
  EXPECT_EQ(common::resolveThreadCount(-2), common::resolveThreadCount(0));
}

TEST(Common, ParallelForRunsEveryTaskOnce)
{
  for (const int threads : { 1, 2, 4 }) {
    for (const int tasks : { 0, 1, 7, 1000 }) {
      std::vector<std::atomic<int>> calls(static_cast<std::size_t>(tasks));
      common::parallelFor(tasks, threads, [&](int t) { ++calls[t]; });
      for (int t = 0; t < tasks; ++t)
        ASSERT_EQ(calls[t].load(), 1) << threads << " threads, task " << t;
    }
  }
  // One thread: in order, on the calling thread.
  std::vector<int> order;
  const auto caller = std::this_thread::get_id();
  bool same_thread = true;
  common::parallelFor(5, 1, [&](int t) {
    order.push_back(t);
    same_thread = same_thread && std::this_thread::get_id() == caller;
  });
  EXPECT_EQ(order, (std::vector<int>{ 0, 1, 2, 3, 4 }));
  EXPECT_TRUE(same_thread);
}

TEST(Common, ParallelForNestsAndServesConcurrentCallers)
{
  // Nested loops and loops started from several user threads at once all finish with
  // every task done (no arena slot is waited for forever).
  std::atomic<long> sum{ 0 };
  const auto work = [&] {
    common::parallelFor(8, 2, [&](int i) {
      common::parallelFor(100, 2, [&](int j) { sum += i * 100 + j; });
    });
  };
  std::vector<std::thread> users;
  for (int u = 0; u < 3; ++u)
    users.emplace_back(work);
  work();
  for (auto& u : users)
    u.join();
  const long once = 799L * 800L / 2L; // sum of 0..799
  EXPECT_EQ(sum.load(), 4 * once);
}

TEST(Common, SpareBuffersKeepCapacity)
{
  using Store = common::SpareBuffers<std::vector<double>>;
  while (Store::take(0).capacity() > 0) {
  } // empty this thread's store
  std::vector<double> v(1000, 1.0);
  const double* data = v.data();
  Store::keep(std::move(v));
  std::vector<double> w = Store::take(500); // room enough: the same storage
  EXPECT_EQ(w.data(), data);
  EXPECT_TRUE(w.empty());
  EXPECT_GE(w.capacity(), 1000u);
  EXPECT_EQ(Store::take(10).capacity(), 0u); // nothing left

  // At most kSlots are kept, the largest ones.
  for (std::size_t i = 1; i <= Store::kSlots + 2; ++i)
    Store::keep(std::vector<double>(100 * i));
  std::size_t kept = 0, smallest = 1u << 30;
  for (std::vector<double> c = Store::take(0); c.capacity() > 0; c = Store::take(0)) {
    ++kept;
    smallest = std::min(smallest, c.capacity());
  }
  EXPECT_EQ(kept, Store::kSlots);
  EXPECT_EQ(smallest, 300u);

  // A shared buffer comes back to the store when its last owner lets go.
  const double* shared_data = nullptr;
  {
    auto shared = Store::makeShared(64);
    shared->assign(64, 2.0);
    shared_data = shared->data();
  }
  EXPECT_EQ(Store::take(64).data(), shared_data);
}

TEST(Common, AnglesRoundTrip)
{
  EXPECT_DOUBLE_EQ(core::degToRad(180.0), M_PI);
  EXPECT_DOUBLE_EQ(core::radToDeg(M_PI / 2.0), 90.0);
  EXPECT_NEAR(core::radToDeg(core::degToRad(0.123)), 0.123, 1e-15);
  static_assert(core::degToRad(90.0) > 1.57 && core::degToRad(90.0) < 1.58,
                "constexpr");
}

TEST(Common, VoxelDownsampleAveragesOneVoxel)
{
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->push_back(pcl::PointXYZ(0.1f, 0.1f, 0.1f));
  cloud->push_back(pcl::PointXYZ(0.3f, 0.1f, 0.1f)); // same 0.5 m voxel as the first
  cloud->push_back(pcl::PointXYZ(5.2f, 0.1f, 0.1f)); // a voxel of its own
  const auto down = common::voxelDownsample<pcl::PointXYZ>(cloud, 0.5);
  ASSERT_EQ(down->size(), 2u);
  bool found_centroid = false;
  for (const auto& p : *down)
    found_centroid = found_centroid || std::abs(p.x - 0.2f) < 1e-6f;
  EXPECT_TRUE(found_centroid);
  EXPECT_EQ(cloud->size(), 3u); // input untouched
}

TEST(Common, VoxelCentroidsAverageWeightsPerVoxel)
{
  common::VoxelCentroids voxels(0.5);
  voxels.add(Eigen::Vector3d(0.1, 0.1, 0.1), 10.0f, 0.2f);
  voxels.add(Eigen::Vector3d(0.3, 0.4, 0.2), 20.0f, 0.6f); // same voxel
  voxels.add(Eigen::Vector3d(-0.1, 0.1, 0.1), 5.0f, 1.0f); // the next one in -x
  voxels.add(Eigen::Vector3d(std::nan(""), 0.0, 0.0));     // skipped
  voxels.add(Eigen::Vector3d(1000.2, -2000.2, 3.3), 1.0f, 0.5f);
  ASSERT_EQ(voxels.size(), 3u);
  int seen = 0;
  for (const auto& c : voxels.centroids()) {
    if (c.position.x() > 0.0 && c.position.x() < 1.0) {
      EXPECT_LT((c.position - Eigen::Vector3d(0.2, 0.25, 0.15)).norm(), 1e-12);
      EXPECT_FLOAT_EQ(c.intensity, 15.0f);
      EXPECT_FLOAT_EQ(c.weight, 0.4f);
      ++seen;
    } else if (c.position.x() < 0.0) {
      EXPECT_FLOAT_EQ(c.weight, 1.0f);
      ++seen;
    } else {
      EXPECT_LT((c.position - Eigen::Vector3d(1000.2, -2000.2, 3.3)).norm(), 1e-9);
      ++seen;
    }
  }
  EXPECT_EQ(seen, 3);
  EXPECT_THROW(common::VoxelCentroids(0.0), std::invalid_argument);
}

TEST(Common, VoxelDownsampleWithoutLeafCopies)
{
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->push_back(pcl::PointXYZ(1.0f, 2.0f, 3.0f));
  const auto copy = common::voxelDownsample<pcl::PointXYZ>(cloud, 0.0);
  ASSERT_EQ(copy->size(), 1u);
  EXPECT_NE(copy.get(), cloud.get());
  EXPECT_FLOAT_EQ((*copy)[0].y, 2.0f);
}

TEST(Common, ConsoleLevelIsRestoredOnEveryExit)
{
  const auto before = pcl::console::getVerbosityLevel();
  {
    common::ScopedConsoleLevel quiet(pcl::console::L_ALWAYS);
    EXPECT_EQ(pcl::console::getVerbosityLevel(), pcl::console::L_ALWAYS);
  }
  EXPECT_EQ(pcl::console::getVerbosityLevel(), before);
  try {
    common::ScopedConsoleLevel quiet(pcl::console::L_DEBUG);
    throw 1;
  } catch (int) {
  }
  EXPECT_EQ(pcl::console::getVerbosityLevel(), before);
}

} // namespace test_common
