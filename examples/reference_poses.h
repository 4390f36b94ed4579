// The programs' reference poses (programs only, not installed): found beside a sequence
// and expressed in the first frame's coordinates. Errors are one-line
// std::runtime_error messages for the program's main to print.
#pragma once

#include <pcl_wgicp/io/sequence.h>

#include <Eigen/Core>

#include <filesystem>
#include <stdexcept>
#include <string>

namespace cli
{

/** The given path, else poses.txt or poses_reference.txt in the folder named on the
 * command line or beside the sequence's frames; empty when there is none. */
inline std::string
findReferencePoses(const std::string& given,
                   const std::string& folder,
                   const std::string& sequence_folder)
{
  namespace fs = std::filesystem;
  if (!given.empty())
    return given;
  for (const fs::path& dir :
       { fs::path(folder), fs::path(sequence_folder).parent_path() })
    for (const char* name : { "poses.txt", "poses_reference.txt" })
      if (fs::exists(dir / name))
        return (dir / name).string();
  return "";
}

/** The n poses of a KITTI pose file from index first on, in the coordinates of the
 * pose at first.
 * \throws std::runtime_error when the file has fewer, or as loadKittiPoses */
inline pcl_wgicp::PoseVector
loadReferencePoses(const std::string& path, std::size_t n, std::size_t first = 0)
{
  pcl_wgicp::PoseVector reference = pcl_wgicp::loadKittiPoses(path);
  if (reference.size() < first + n)
    throw std::runtime_error(path + " has " + std::to_string(reference.size())
                             + " poses for frames " + std::to_string(first) + " to "
                             + std::to_string(first + n - 1));
  reference.erase(reference.begin(),
                  reference.begin() + static_cast<std::ptrdiff_t>(first));
  reference.resize(n);
  const Eigen::Matrix4d first_inverse = reference.front().inverse();
  for (Eigen::Matrix4d& T : reference)
    T = first_inverse * T;
  return reference;
}

} // namespace cli
