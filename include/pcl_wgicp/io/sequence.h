/*
 * pcl_wgicp — lidar sequences on disk: KITTI .bin scans, folders of PCD files, KITTI pose and
 * calibration files.
 *
 * Conventions. A KITTI pose file holds one pose a line, 12 numbers, the row-major top 3×4 of a
 * 4×4 rigid transform. Poses written by this project are lidar poses in frame 0's lidar
 * coordinates: p_0 = T_i · p_i. KITTI's published ground truth is in the left camera frame; turn it
 * into lidar poses with cameraToLidarPoses() and the calibration Tr (velodyne → camera).
 */
#pragma once

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace pcl_wgicp {

/** \brief Thrown for unreadable or malformed sequence files. what() is one line that names the file
  * and, where it applies, the line number or byte offset of the problem.
  */
class SequenceError : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

/** \brief A list of 4×4 poses (double precision, aligned allocator for fixed-size Eigen types). */
using PoseVector = std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>>;

/** \brief Read a KITTI Velodyne scan: little-endian float32 records (x, y, z, intensity).
  * \param[in] path the .bin file
  * \return the cloud, in file order, is_dense = true
  * \throws SequenceError if the file cannot be read, its size is not a multiple of 16 bytes, or a
  *         value is not finite (with the byte offset of the first bad record)
  */
pcl::PointCloud<pcl::PointXYZI>::Ptr
loadKittiBin(const std::string& path);

/** \brief Write a cloud as a KITTI Velodyne scan (float32 x, y, z, intensity, 16 bytes a point).
  * \throws SequenceError if the file cannot be written
  */
void
saveKittiBin(const std::string& path, const pcl::PointCloud<pcl::PointXYZI>& cloud);

/** \brief Read a PCD file (ascii, binary or binary_compressed) into x, y, z, intensity.
  *
  * The header and the size of the data section are checked before PCL decodes the file, so a
  * truncated or corrupt file gives one clear error instead of PCL's console output. A missing
  * intensity field reads as 0. NaN coordinates are legal in PCD and are kept (is_dense = false).
  * \throws SequenceError naming the file and the header line or byte offset of the problem
  */
pcl::PointCloud<pcl::PointXYZI>::Ptr
loadPcd(const std::string& path);

/** \brief Read a PLY file into x, y, z, intensity (intensity from an `intensity` or
  * `scalar_intensity` vertex property, else 0).
  * \throws SequenceError naming the file when it is missing, unreadable or has no x, y, z
  */
pcl::PointCloud<pcl::PointXYZI>::Ptr
loadPly(const std::string& path);

/** \brief Read one cloud by extension: .pcd (loadPcd), .ply (loadPly) or KITTI .bin
  * (loadKittiBin), case-insensitive.
  * \throws SequenceError naming the file, also for an unknown extension
  */
pcl::PointCloud<pcl::PointXYZI>::Ptr
loadCloud(const std::string& path);

/** \brief Read a KITTI pose file: one pose a line, 12 finite numbers (row-major 3×4).
  * Blank lines are allowed only at the end of the file.
  * \throws SequenceError naming the file and line for a wrong count, a non-number, a non-finite
  *         value, or an empty file
  */
PoseVector
loadKittiPoses(const std::string& path);

/** \brief Write poses in KITTI format (12 numbers a line, %.9e, the last row of each matrix is not
  * written). \throws SequenceError if the file cannot be written
  */
void
saveKittiPoses(const std::string& path, const PoseVector& poses);

/** \brief Read the velodyne → camera transform Tr (p_cam = Tr · p_velo) from a KITTI calibration
  * file: the odometry benchmark's `Tr:` line (12 numbers), or, failing that, the raw data's
  * calib_velo_to_cam.txt `R:` (9) and `T:` (3) lines.
  * \throws SequenceError when neither is present or a line is malformed
  */
Eigen::Matrix4d
loadKittiCalibration(const std::string& path);

/** \brief Tr (velodyne → left camera) of KITTI odometry sequences 00–02 (from their calib.txt).
  * Sequences 04–10 use other calibrations: read theirs with loadKittiCalibration().
  */
Eigen::Matrix4d
kitti00VelodyneToCamera();

/** \brief Convert camera-frame poses (KITTI ground truth) to lidar-frame poses:
  * T_lidar_i = Tr⁻¹ · T_cam_i · Tr.
  * \param[in] camera_poses poses of the left camera in camera 0's frame
  * \param[in] velo_to_cam Tr, p_cam = Tr · p_velo
  */
PoseVector
cameraToLidarPoses(const PoseVector& camera_poses, const Eigen::Matrix4d& velo_to_cam);

/** \brief A lidar sequence on disk: a folder of PCD files (sorted by file name) or of KITTI .bin
  * scans. Frames are loaded lazily, one at a time.
  */
class LidarSequence {
public:
  /** \brief How the frames are stored. */
  enum class Format { PCD, KITTI_BIN };

  /** \brief Open a sequence folder.
    * \param[in] folder a folder of .pcd or .bin files, or a folder holding a `velodyne/` (KITTI)
    *            or `pcd/` subfolder
    * \throws SequenceError if the folder does not exist, holds no frames, or mixes .pcd and .bin
    */
  explicit LidarSequence(const std::string& folder);

  /** \brief Number of frames. */
  std::size_t
  size() const
  {
    return frame_paths_.size();
  }

  /** \brief Paths of the frames, in sequence order. */
  const std::vector<std::string>&
  getFramePaths() const
  {
    return frame_paths_;
  }

  /** \brief The folder the frames were found in. */
  const std::string&
  getFolder() const
  {
    return folder_;
  }

  /** \brief Storage format of the frames. */
  Format
  getFormat() const
  {
    return format_;
  }

  /** \brief Load frame i. header.seq is set to i, header.frame_id to "velodyne".
    * \throws std::out_of_range for i ≥ size(), SequenceError for a malformed file
    */
  pcl::PointCloud<pcl::PointXYZI>::Ptr
  load(std::size_t i) const;

private:
  std::string folder_;
  Format format_ = Format::PCD;
  std::vector<std::string> frame_paths_;
};

} // namespace pcl_wgicp
