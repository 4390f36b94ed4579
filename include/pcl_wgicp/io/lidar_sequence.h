/*
 * pcl_wgicp — a lidar sequence on disk: a folder of PCD files or of KITTI .bin scans.
 */
#pragma once

#include <pcl_wgicp/io/pcd_reader.h>
#include <pcl_wgicp/io/sequence_error.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cstddef>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace io
{

/** \brief A lidar sequence on disk: a folder of PCD files (sorted by file name) or of
 * KITTI .bin scans. Frames are loaded lazily, one at a time.
 */
class LidarSequence
{
public:
  /** \brief How the frames are stored. */
  enum class Format { PCD, KITTI_BIN };

  /** \brief Open a sequence folder.
   * \param[in] folder a folder of .pcd or .bin files, or a folder holding a `velodyne/`
   * (KITTI) or `pcd/` subfolder \throws SequenceError if the folder does not exist,
   * holds no frames, or mixes .pcd and .bin
   */
  explicit LidarSequence(const std::string& folder);

  /** \brief Number of frames. */
  std::size_t size() const
  {
    return frame_paths_.size();
  }

  /** \brief Paths of the frames, in sequence order. */
  const std::vector<std::string>& getFramePaths() const
  {
    return frame_paths_;
  }

  /** \brief The folder the frames were found in. */
  const std::string& getFolder() const
  {
    return folder_;
  }

  /** \brief Storage format of the frames. */
  Format getFormat() const
  {
    return format_;
  }

  /** \brief Load frame i. header.seq is set to i, header.frame_id to "velodyne".
   * \param[out] times if not null, the frame's per-point time field (PCD only; empty
   * field name when there is none)
   * \throws std::out_of_range for i ≥ size(), SequenceError for a malformed file
   */
  pcl::PointCloud<pcl::PointXYZI>::Ptr load(std::size_t i,
                                            PointTimes* times = nullptr) const;

private:
  std::string folder_;
  Format format_ = Format::PCD;
  std::vector<std::string> frame_paths_;
};

} // namespace io
} // namespace pcl_wgicp
