/**
 * Writing an odometry run: the poses in KITTI format and one CSV line per frame.
 *
 * The per-frame CSV has the columns
 *   frame,file,tx,ty,tz,converged,rpe_t_m,rpe_r_deg,points_voxel,ms_load,
 *   ms_preprocessing,ms_inference,ms_alignment
 * (positions in metres in frame 0's coordinates; the relative pose error of frame i
 * against i - 1 in metres and degrees, nan for frame 0 or without reference; times in
 * milliseconds: loading, deskewing + downsampling, neighbourhoods + network,
 * registration).
 */
#pragma once

#include <pcl_wgicp/eval/odometry_metrics.h>
#include <pcl_wgicp/odometry/odometry.h>

#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace io
{

/** \brief Write the poses of the records (T_0_i) in KITTI format.
 * \throws SequenceError when the file cannot be written */
void saveOdometryPoses(const std::string& path,
                       const std::vector<odometry::FrameRecord>& records);

/** \brief Write the per-frame CSV of an odometry run.
 * \param[in] path the CSV file
 * \param[in] records one per frame
 * \param[in] file_names the frames' file names (column "file"), one per record
 * \param[in] ms_load milliseconds spent loading each frame, one per record
 * \param[in] rpe relative pose errors of frames 1 ... n-1, or nullptr (nan columns)
 * \throws SequenceError when the sizes differ or the file cannot be written */
void saveOdometryFramesCsv(const std::string& path,
                           const std::vector<odometry::FrameRecord>& records,
                           const std::vector<std::string>& file_names,
                           const std::vector<double>& ms_load,
                           const RelativePoseErrors* rpe);

} // namespace io
} // namespace pcl_wgicp
