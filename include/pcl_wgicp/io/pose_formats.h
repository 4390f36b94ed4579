/*
 * pcl_wgicp — trajectories in the TUM RGB-D format, which evo (evo_ape, evo_rpe,
 * evo_traj) and most SLAM tools read:
 *
 *   # timestamp tx ty tz qx qy qz qw
 *   0.000000 0.000000 0.000000 0.000000 0.000000000 0.000000000 0.000000000 1.000000000
 *
 * One pose a line: the time in seconds, the translation in metres and the rotation as a
 * unit quaternion (x, y, z, w). Lines starting with '#' and blank lines are comments.
 * The KITTI pose format (12 numbers a line) is in pcl_wgicp/io/sequence.h.
 */
#pragma once

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <stdexcept>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace io
{

/** \brief Thrown for unreadable, unwritable or malformed pose files; what() is one line
 * naming the file and, for a bad line, its number. */
class PoseFormatError : public std::runtime_error
{
public:
  using std::runtime_error::runtime_error;
};

/** \brief 4×4 rigid poses (the same type as pcl_wgicp::PoseVector). */
using Poses = std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>>;

/** \brief A trajectory with a time stamp per pose. */
struct StampedPoses {
  std::vector<double> timestamps; ///< seconds, one per pose
  Poses poses;                    ///< rigid transforms
};

/** \brief Time stamps for poses without recorded times: i · period seconds (default 0.1
 * s, a 10 Hz lidar). */
std::vector<double> uniformTimestamps(std::size_t count, double period = 0.1);

/** \brief Time stamps of a sequence's frames: the first `count` lines of a KITTI
 * times.txt (one time in seconds a line) in the folder or its parent (for
 * <sequence>/velodyne), else uniformTimestamps(count) when there is none or it is
 * shorter or malformed. */
std::vector<double> sequenceTimestamps(const std::string& folder, std::size_t count);

/** \brief Write a TUM trajectory file (with a '#' header line).
 * \param[in] path       output file
 * \param[in] poses      rigid transforms (rotation part orthonormalised before
 * conversion) \param[in] timestamps seconds, as many as poses \throws PoseFormatError
 * on a size mismatch, a non-finite pose or a write error
 */
void saveTumPoses(const std::string& path,
                  const Poses& poses,
                  const std::vector<double>& timestamps);

/** \brief Read a TUM trajectory file.
 * \throws PoseFormatError when the file cannot be read, a line does not hold 8 finite
 * numbers or a quaternion has zero length (quaternions are normalised)
 */
StampedPoses loadTumPoses(const std::string& path);

} // namespace io
} // namespace pcl_wgicp
