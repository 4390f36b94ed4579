// Training and evaluation data: sequences in memory and per-cloud features.
#include <pcl_wgicp/common/voxel_downsample.h>
#include <pcl_wgicp/train/dataset.h>

#include <pcl_wgicp/core/cell_neighbourhoods.h>
#include <pcl_wgicp/core/deskew.h>
#include <pcl_wgicp/core/point_features.h>
#include <pcl_wgicp/odometry/odometry.h>

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <string>

namespace pcl_wgicp
{
namespace train
{

std::string
defaultDataDirectory()
{
  const char* env = std::getenv("PCL_WGICP_DATA_DIR");
  return env && *env ? std::string(env) : std::string("../shared/data");
}

bool
isDataDirectory(const std::string& path)
{
  return !path.empty() && std::ifstream(path + "/README.md").good();
}

Cloud::Ptr
downsample(const pcl::PointCloud<pcl::PointXYZI>& cloud, double voxel)
{
  Cloud::Ptr finite(new Cloud);
  finite->reserve(cloud.size());
  for (const auto& p : cloud)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))
      finite->push_back(pcl::PointXYZ(p.x, p.y, p.z));
  finite->width = static_cast<std::uint32_t>(finite->size());
  finite->height = 1;
  finite->is_dense = true;
  if (voxel <= 0.0)
    return finite;
  return common::voxelDownsample<pcl::PointXYZ>(finite, voxel);
}

namespace
{

/** The sequence of frames [first, last) of a real sequence folder, named after them,
 * with their reference poses in frame first's coordinates and no clouds yet: use(raw
 * scan, sequence) sees the frames in order. */
Sequence
readRealSequence(
    const std::string& folder,
    const std::string& poses_path,
    std::size_t first,
    std::size_t last,
    const std::function<void(pcl::PointCloud<pcl::PointXYZI>::Ptr, Sequence&)>& use)
{
  const LidarSequence sequence(folder);
  const PoseVector poses = loadKittiPoses(poses_path);
  if (poses.size() != sequence.size())
    throw SequenceError(poses_path + ": " + std::to_string(poses.size()) + " poses for "
                        + std::to_string(sequence.size()) + " frames in " + folder);
  last = std::min(last, sequence.size());
  if (first >= last)
    throw SequenceError(folder + ": the frame range [" + std::to_string(first) + ", "
                        + std::to_string(last) + ") is empty");
  Sequence out;
  out.exact_poses = false;
  out.name = "real[" + std::to_string(first) + "," + std::to_string(last) + ")";
  const Eigen::Matrix4d origin_inverse = poses[first].inverse();
  for (std::size_t i = first; i < last; ++i) {
    out.poses.push_back(origin_inverse * poses[i]);
    use(sequence.load(i), out);
  }
  return out;
}

} // namespace

Sequence
loadRealSequence(const std::string& folder,
                 const std::string& poses_path,
                 std::size_t first,
                 std::size_t last,
                 double voxel)
{
  return readRealSequence(
      folder,
      poses_path,
      first,
      last,
      [voxel](pcl::PointCloud<pcl::PointXYZI>::Ptr raw, Sequence& out) {
        out.clouds.push_back(downsample(*raw, voxel));
      });
}

Sequence
loadRealSequenceDeskewed(const std::string& folder,
                         const std::string& poses_path,
                         std::size_t first,
                         std::size_t last,
                         double voxel,
                         double frame_period,
                         int threads,
                         bool own_motion)
{
  if (!(frame_period > 0.0))
    throw SequenceError("loadRealSequenceDeskewed: the frame period must be > 0");
  odometry::OdometryOptions options;
  options.voxel_size = voxel;
  options.deskew = true;
  options.frame_period = frame_period;
  options.threads = threads;
  odometry::Odometry<pcl::PointXYZI> plain(options);
  // The raw scans are read once: kept for the deskewing after plain odometry's pass.
  std::vector<pcl::PointCloud<pcl::PointXYZI>::Ptr> raw;
  Sequence out
      = readRealSequence(folder,
                         poses_path,
                         first,
                         last,
                         [&](pcl::PointCloud<pcl::PointXYZI>::Ptr scan, Sequence&) {
                           plain.addFrame(scan);
                           raw.push_back(std::move(scan));
                         });
  out.name += own_motion ? " deskewed (own motion)" : " deskewed";
  const std::vector<odometry::FrameRecord>& records = plain.getRecords();
  for (std::size_t k = 0; k < raw.size(); ++k) {
    const std::size_t source = own_motion ? std::max<std::size_t>(k, 1)
                               : k < 2    ? 1
                                          : k - 1;
    const Eigen::Matrix4d motion
        = raw.size() < 2 ? Eigen::Matrix4d::Identity() : records[source].relative;
    const core::SweepMotion sweep(motion, frame_period);
    pcl::PointCloud<pcl::PointXYZI> deskewed = *raw[k];
    for (pcl::PointXYZI& p : deskewed)
      sweep.apply(p.x, p.y, p.z);
    out.clouds.push_back(downsample(deskewed, voxel));
  }
  return out;
}

PoseVector
simulatorPath(const std::string& trajectory_path, std::size_t start, std::size_t frames)
{
  if (trajectory_path.empty()) {
    const PoseVector path = LidarSimulator::builtinPath(start + frames);
    return PoseVector(path.begin() + static_cast<std::ptrdiff_t>(start), path.end());
  }
  const PoseVector poses
      = cameraToLidarPoses(loadKittiPoses(trajectory_path), kitti00VelodyneToCamera());
  if (start + frames > poses.size())
    throw SequenceError(trajectory_path + ": " + std::to_string(poses.size())
                        + " poses, fewer than the " + std::to_string(start + frames)
                        + " asked for");
  return PoseVector(poses.begin() + static_cast<std::ptrdiff_t>(start),
                    poses.begin() + static_cast<std::ptrdiff_t>(start + frames));
}

Sequence
simulateSequence(const PoseVector& path,
                 const LidarSimulatorParameters& parameters,
                 double voxel,
                 const std::string& name)
{
  const LidarSimulator simulator(path, parameters);
  Sequence out;
  out.name = name;
  out.exact_poses = true;
  out.poses = simulator.getPoses();
  for (std::size_t i = 0; i < simulator.size(); ++i)
    out.clouds.push_back(downsample(*simulator.simulateFrame(i).cloud, voxel));
  return out;
}

Sequence
simulateDrive(const SimulatedDrive& drive,
              const std::string& data_dir,
              const LidarSimulatorParameters& parameters,
              double voxel)
{
  std::string trajectory;
  if (!data_dir.empty() && !drive.trajectory.empty()) {
    const std::string path = data_dir + "/kitti_odometry_poses/" + drive.trajectory;
    if (std::ifstream(path).good())
      trajectory = path;
  }
  LidarSimulatorParameters p = parameters;
  p.seed = drive.seed;
  const std::string name = "sim seed " + std::to_string(drive.seed) + " on "
                           + (trajectory.empty() ? std::string("the built-in path")
                                                 : "KITTI " + drive.trajectory)
                           + " [" + std::to_string(drive.start) + ","
                           + std::to_string(drive.start + drive.frames) + ")";
  return simulateSequence(
      simulatorPath(trajectory, drive.start, drive.frames), p, voxel, name);
}

Eigen::Matrix4d
relativePose(const Sequence& sequence, std::size_t target, std::size_t source)
{
  return sequence.poses.at(target).inverse() * sequence.poses.at(source);
}

bool
computeCloudFeatures(const Cloud& cloud,
                     int k,
                     double covariance_epsilon,
                     int threads,
                     CloudFeatures& out,
                     std::string& error,
                     core::FeatureNeighbourhood neighbourhood)
{
  const std::size_t n = cloud.size();
  out.points.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    out.points[i] = Eigen::Vector3f(cloud[i].x, cloud[i].y, cloud[i].z);
  core::KdTree tree;
  tree.build(out.points);
  out.covariances = std::make_shared<core::Matrix3dVector>();
  if (!core::computeCovariances(tree,
                                out.points,
                                k,
                                covariance_epsilon,
                                threads,
                                *out.covariances,
                                &out.eigen)) {
    error = "the cloud has " + std::to_string(tree.size())
            + " finite points, fewer than k = " + std::to_string(k);
    return false;
  }
  if (tree.size() != n) {
    error = "the cloud has non-finite points";
    return false;
  }
  const bool cells = neighbourhood == core::FeatureNeighbourhood::cells;
  std::vector<double> plane_offsets;
  std::vector<core::NeighbourhoodEigen> cell_eigen;
  if (cells)
    core::computeCellNeighbourhoods(
        out.points, core::kFeatureCellSize, threads, cell_eigen, &plane_offsets);
  const std::vector<core::NeighbourhoodEigen>& shape = cells ? cell_eigen : out.eigen;
  out.features.resize(core::kNumGeometricFeatures, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    float* column = out.features.col(static_cast<Eigen::Index>(i)).data();
    core::computePointFeatures(
        out.points[i].cast<double>(), shape[i].eigenvalues, shape[i].normal, column);
    if (cells)
      column[core::kCellPlaneOffsetFeature] = static_cast<float>(plane_offsets[i]);
  }
  return true;
}

} // namespace train
} // namespace pcl_wgicp
