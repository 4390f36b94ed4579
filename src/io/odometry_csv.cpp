// Writing an odometry run (io/odometry_csv.h).
#include <pcl_wgicp/io/odometry_csv.h>

#include <pcl_wgicp/common/atomic_file.h>

#include <cmath>
#include <cstdio>
#include <ostream>

namespace pcl_wgicp
{
namespace io
{

void
saveOdometryPoses(const std::string& path,
                  const std::vector<odometry::FrameRecord>& records)
{
  PoseVector poses;
  poses.reserve(records.size());
  for (const odometry::FrameRecord& r : records)
    poses.push_back(r.pose);
  saveKittiPoses(path, poses);
}

void
saveOdometryFramesCsv(const std::string& path,
                      const std::vector<odometry::FrameRecord>& records,
                      const std::vector<std::string>& file_names,
                      const std::vector<double>& ms_load,
                      const RelativePoseErrors* rpe)
{
  const std::size_t n = records.size();
  if (file_names.size() < n || ms_load.size() < n
      || (rpe && n > 0
          && (rpe->translation_m.size() + 1 < n || rpe->rotation_deg.size() + 1 < n)))
    throw SequenceError(path
                        + ": fewer file names, load times or pose errors than frames");
  common::writeStreamAtomically<SequenceError>(path, [&](std::ostream& out) {
    out << "frame,file,tx,ty,tz,converged,rpe_t_m,rpe_r_deg,points_voxel,ms_load,ms_"
           "preprocessing,"
           "ms_inference,ms_alignment\n";
    char line[512];
    for (std::size_t i = 0; i < n; ++i) {
      const odometry::FrameRecord& r = records[i];
      const double rt = rpe && i > 0 ? rpe->translation_m[i - 1] : std::nan("");
      const double rr = rpe && i > 0 ? rpe->rotation_deg[i - 1] : std::nan("");
      std::snprintf(line,
                    sizeof(line),
                    "%zu,%s,%.6f,%.6f,%.6f,%d,%.6f,%.6f,%zu,%.3f,%.3f,%.3f,%.3f\n",
                    i,
                    file_names[i].c_str(),
                    r.pose(0, 3),
                    r.pose(1, 3),
                    r.pose(2, 3),
                    r.converged ? 1 : 0,
                    rt,
                    rr,
                    r.points,
                    ms_load[i],
                    r.ms.deskew + r.ms.downsample,
                    r.ms.neighbourhoods + r.ms.network,
                    r.ms.registration);
      out << line;
    }
  });
}

} // namespace io
} // namespace pcl_wgicp
