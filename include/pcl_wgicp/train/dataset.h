/**
 * Data for training and evaluating the weight network: lidar sequences with poses
 * (real scans with reference poses, simulated drives with exact poses), downsampled
 * once and kept in memory, and the per-cloud quantities the network and the
 * registration share (neighbourhood covariances and the network's input features).
 *
 * computeCloudFeatures() is the same computation PointWeightEstimation performs
 * (same kd-tree, covariance routine and feature order), split out so that training
 * and evaluation can time the stages and reuse them; tests/test_trainer.cpp checks
 * that the two agree bit for bit.
 */
#pragma once

#include <pcl_wgicp/core/covariance.h>
#include <pcl_wgicp/core/kdtree.h>
#include <pcl_wgicp/core/point_features.h>
#include <pcl_wgicp/io/sequence.h>
#include <pcl_wgicp/sim/lidar_simulator.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace train
{

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

/** \brief A sequence of downsampled scans with the pose of every scan. */
struct Sequence {
  /** \brief A readable name, e.g. "real[44,55)" or "sim seed 7". */
  std::string name;
  /** \brief Downsampled scans in the sensor frame; every point finite. */
  std::vector<Cloud::Ptr> clouds;
  /** \brief Pose of frame i in frame 0's lidar coordinates (p_0 = T_i p_i). */
  PoseVector poses;
  /** \brief True when the poses are exact (simulated), false for reference poses. */
  bool exact_poses = false;
};

/** \brief The data folder to use when none is given: $PCL_WGICP_DATA_DIR when set and
 * not empty, else "../shared/data" (next to a checkout run from its root). */
std::string defaultDataDirectory();

/** \brief Whether path is the project's data folder (it holds the data's README.md). */
bool isDataDirectory(const std::string& path);

/** \brief Voxel-grid downsampling (centroid per voxel) that drops non-finite points.
 * \param[in] cloud the scan
 * \param[in] voxel leaf size in metres; 0 keeps every finite point
 */
Cloud::Ptr downsample(const pcl::PointCloud<pcl::PointXYZI>& cloud, double voxel);

/** \brief Frames [first, last) of a real sequence folder with its KITTI pose file.
 * \param[in] folder a folder LidarSequence opens (PCDs or KITTI .bin)
 * \param[in] poses_path poses of every frame of the folder (KITTI format)
 * \param[in] first first frame
 * \param[in] last one past the last frame; clamped to the sequence length
 * \param[in] voxel downsampling leaf size in metres
 * \throws SequenceError when the folder or pose file is unreadable, the pose file
 *         has a different number of frames, or the range is empty
 * The returned poses are re-expressed relative to frame `first`. */
Sequence loadRealSequence(const std::string& folder,
                          const std::string& poses_path,
                          std::size_t first,
                          std::size_t last,
                          double voxel);

/** \brief As loadRealSequence, with every raw scan deskewed (core/deskew.h, KITTI's
 * HDL-64E timing) before the downsampling, by the motion that plain deskewing
 * odometry (odometry::Odometry, our registration, no weights) estimates causally, as
 * the pipeline deskews: frame i >= 2 with the relative pose registered for frame
 * i - 1, frames 0 and 1 with frame 1's. The reference poses are not used for it.
 * \param[in] frame_period seconds between consecutive frames of the folder, > 0
 * \param[in] threads threads of that odometry (0 = all)
 * \param[in] own_motion deskew frame i with the motion registered for frame i itself
 * instead (what a second deskew-and-register pass would use; not causal) */
Sequence loadRealSequenceDeskewed(const std::string& folder,
                                  const std::string& poses_path,
                                  std::size_t first,
                                  std::size_t last,
                                  double voxel,
                                  double frame_period,
                                  int threads = 0,
                                  bool own_motion = false);

/** \brief An ego path for the simulator: frames [start, start + frames) of a KITTI
 * camera-frame trajectory converted to lidar poses with KITTI 00's calibration, or,
 * when trajectory_path is empty, the simulator's built-in drive.
 * \throws SequenceError when the file is unreadable or too short */
PoseVector simulatorPath(const std::string& trajectory_path,
                         std::size_t start,
                         std::size_t frames);

/** \brief Simulate a drive and downsample it.
 * \param[in] path ego path (simulatorPath)
 * \param[in] parameters lidar, scene and seed
 * \param[in] voxel downsampling leaf size in metres
 * \param[in] name the sequence's name */
Sequence simulateSequence(const PoseVector& path,
                          const LidarSimulatorParameters& parameters,
                          double voxel,
                          const std::string& name);

/** \brief T_target_source = T_target^-1 T_source for frames of one sequence. */
Eigen::Matrix4d
relativePose(const Sequence& sequence, std::size_t target, std::size_t source);

/** \brief What the weight network and the registration need of one cloud. */
struct CloudFeatures {
  /** \brief The cloud's points (all finite). */
  core::KdTree::Points points;
  /** \brief Regularised GICP covariances (k neighbours), indexed like the cloud. */
  std::shared_ptr<core::Matrix3dVector> covariances;
  /** \brief Raw k-neighbour eigen-decompositions (of the covariances' neighbourhoods,
   * whatever the features' neighbourhood), indexed like the cloud. */
  std::vector<core::NeighbourhoodEigen> eigen;
  /** \brief Network inputs, core::numPointFeatures(false) x N (no intensity). */
  Eigen::MatrixXf features;
};

/** \brief Neighbourhoods, covariances and geometric network inputs of a finite cloud,
 * the inputs exactly as PointWeightEstimation<pcl::PointXYZ> computes them for a
 * model with these features. The k-neighbour covariances are computed for every
 * point either way (training registers with all of them); with
 * FeatureNeighbourhood::cells the shape features come from the cell blocks
 * (core/cell_neighbourhoods.h); `eigen` is the k neighbours' either way.
 * \return false (and a reason in error) when the cloud has fewer than k points */
bool computeCloudFeatures(const Cloud& cloud,
                          int k,
                          double covariance_epsilon,
                          int threads,
                          CloudFeatures& out,
                          std::string& error,
                          core::FeatureNeighbourhood neighbourhood
                          = core::FeatureNeighbourhood::nearest);

/** \brief A simulated drive: scene seed and ego path. */
struct SimulatedDrive {
  std::uint64_t seed = 1;
  /** \brief KITTI trajectory file name under <data>/kitti_odometry_poses/ ("" =
   * built-in path). */
  std::string trajectory;
  std::size_t start = 0;
  std::size_t frames = 40;
};

/** \brief The project's data splits, shared by wgicp_train and wgicp_evaluate and
 * documented in models/MODEL_CARD.md and docs/RESULTS.md. The real drive
 * (kitti_raw_0005_even, 77 scans) is split by time into contiguous blocks; the
 * simulated drives differ by seed and by KITTI trajectory. */
struct DataSplits {
  std::size_t real_train_first = 0, real_train_last = 44;
  std::size_t real_validation_first = 44, real_validation_last = 55;
  std::size_t real_test_first = 55, real_test_last = 77;
  /** \brief Seconds between consecutive real frames: kitti_raw_0005_even holds every
   * second frame of a 10 Hz drive. */
  double real_frame_period = 0.2;
  std::vector<SimulatedDrive> sim_train{ { 101, "00.txt", 0, 40 },
                                         { 102, "00.txt", 1000, 40 },
                                         { 103, "00.txt", 2000, 40 },
                                         { 104, "00.txt", 3000, 40 } };
  std::vector<SimulatedDrive> sim_validation{ { 201, "02.txt", 0, 30 } };
  /** \brief Simulated drives in dense traffic (SceneParameters::traffic_vehicles =
   * kTrafficVehicles): training and validation, other seeds and frames than above. */
  std::vector<SimulatedDrive> sim_train_traffic{ { 111, "00.txt", 500, 40 },
                                                 { 112, "00.txt", 1500, 40 },
                                                 { 113, "00.txt", 2500, 40 },
                                                 { 114, "00.txt", 3500, 40 } };
  std::vector<SimulatedDrive> sim_validation_traffic{ { 211, "02.txt", 500, 30 } };
  static constexpr int kTrafficVehicles = 8;
  std::vector<SimulatedDrive> sim_test{ { 301, "05.txt", 0, 40 },
                                        { 302, "07.txt", 0, 40 },
                                        { 303, "08.txt", 0, 40 } };
};

/** \brief Simulate a drive (downsampled): its trajectory is looked up under
 * data_dir/kitti_odometry_poses/, or the built-in path is used when data_dir is
 * empty or the file is absent (then the name says so). */
Sequence simulateDrive(const SimulatedDrive& drive,
                       const std::string& data_dir,
                       const LidarSimulatorParameters& parameters,
                       double voxel);

} // namespace train
} // namespace pcl_wgicp
