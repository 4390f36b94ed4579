// The small shared helpers: thread count, angle conversion, voxel downsampling.
#include <pcl_wgicp/common/console_level.h>
#include <pcl_wgicp/common/threads.h>
#include <pcl_wgicp/common/voxel_downsample.h>
#include <pcl_wgicp/core/angles.h>

#include <pcl/point_types.h>

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace pcl_wgicp;

TEST(Common, ThreadCountKeepsPositiveRequests)
{
  EXPECT_EQ(common::resolveThreadCount(3), 3);
  EXPECT_EQ(common::resolveThreadCount(1), 1);
  EXPECT_GE(common::resolveThreadCount(0), 1);
  EXPECT_EQ(common::resolveThreadCount(-2), common::resolveThreadCount(0));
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
