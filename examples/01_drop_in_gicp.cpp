// Drop-in replacement: a program written the way people use
// pcl::GeneralizedIterativeClosestPoint, in which only the class name changed (see the
// line marked "the only change").
//
//   01_drop_in_gicp source.pcd target.pcd [leaf_size_m]
//
// Without arguments it aligns two copies of a small synthetic scene, one rotated by 5
// degrees.
#include <pcl_wgicp/wgicp.h>

#include <pcl/common/transforms.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <string>

using PointT = pcl::PointXYZ;
using Cloud = pcl::PointCloud<PointT>;

namespace
{

Cloud::Ptr
syntheticScene()
{
  Cloud::Ptr cloud(new Cloud);
  for (int i = 0; i < 60; ++i)
    for (int j = 0; j < 60; ++j) {
      const float u = -6.0f + 0.2f * i, v = -6.0f + 0.2f * j;
      cloud->push_back(PointT(u, v, 0.05f * std::sin(u)));       // ground
      cloud->push_back(PointT(6.0f, u, 3.0f + 0.5f * v / 6.0f)); // wall
      cloud->push_back(PointT(u, 6.0f, 3.0f + 0.5f * v / 6.0f)); // wall
    }
  return cloud;
}

} // namespace

int
main(int argc, char** argv)
{
  if (argc == 2 && (std::string(argv[1]) == "-h" || std::string(argv[1]) == "--help")) {
    std::cout << "Usage: " << argv[0] << " [source.pcd target.pcd [leaf_size_m]]\n"
              << "Aligns two clouds with pcl_wgicp as a drop-in for pcl::GICP; without "
                 "arguments,\n"
              << "two copies of a synthetic scene, one rotated by 5 degrees.\n";
    return 0;
  }
  Cloud::Ptr source(new Cloud), target(new Cloud);
  if (argc >= 3) {
    if (pcl::io::loadPCDFile(argv[1], *source) != 0
        || pcl::io::loadPCDFile(argv[2], *target) != 0) {
      std::cerr << "error: cannot read " << argv[1] << " or " << argv[2] << "\n";
      return 1;
    }
    const float leaf = argc >= 4 ? std::strtof(argv[3], nullptr) : 0.25f;
    if (leaf > 0.0f) {
      pcl::VoxelGrid<PointT> grid;
      grid.setLeafSize(leaf, leaf, leaf);
      Cloud::Ptr s(new Cloud), t(new Cloud);
      grid.setInputCloud(source);
      grid.filter(*s);
      grid.setInputCloud(target);
      grid.filter(*t);
      source = s;
      target = t;
    }
  } else {
    target = syntheticScene();
    Eigen::Affine3f motion = Eigen::Affine3f::Identity();
    motion.rotate(
        Eigen::AngleAxisf(5.0f * float(M_PI) / 180.0f, Eigen::Vector3f::UnitZ()));
    motion.translation() << 0.3f, -0.2f, 0.05f;
    pcl::transformPointCloud(*target, *source, motion.inverse());
  }

  // The only change from a pcl::GeneralizedIterativeClosestPoint program is this type.
  using GICP = pcl_wgicp::WeightedGeneralizedIterativeClosestPoint<PointT, PointT>;
  GICP::Ptr gicp(new GICP);
  gicp->setMaxCorrespondenceDistance(1.0);
  gicp->setMaximumIterations(64);
  gicp->setTransformationEpsilon(1e-4);
  gicp->setCorrespondenceRandomness(20);
  gicp->setInputSource(source);
  gicp->setInputTarget(target);

  Eigen::Matrix4f guess = Eigen::Matrix4f::Identity();
  Cloud aligned;
  const auto t0 = std::chrono::steady_clock::now();
  gicp->align(aligned, guess);
  const auto t1 = std::chrono::steady_clock::now();

  std::cout << "points: " << source->size() << " -> " << target->size() << "\n"
            << "converged: " << (gicp->hasConverged() ? "yes" : "no") << "\n"
            << "fitness: " << gicp->getFitnessScore() << "\n"
            << "time: " << std::chrono::duration<double, std::milli>(t1 - t0).count()
            << " ms\n"
            << "transformation (target <- source):\n"
            << gicp->getFinalTransformation() << "\n";
  return gicp->hasConverged() ? 0 : 2;
}
