// Private to the mapper's sources: its state.
#pragma once

#include <pcl_wgicp/mapping/loop_verifier.h>
#include <pcl_wgicp/mapping/mapper.h>
#include <pcl_wgicp/mapping/pose_graph.h>
#include <pcl_wgicp/mapping/scan_context.h>

#include <memory>
#include <vector>

namespace pcl_wgicp
{
namespace mapping
{

struct Mapper::Impl {
  explicit Impl(const MappingOptions& o)
      : options(o), odometry(o.odometry), descriptors(o.loops.descriptor),
        verifier(o.loops, o.odometry.threads, o.odometry.covariance_neighbours)
  {
  }

  struct Keyframe {
    std::size_t frame = 0;
    Cloud::ConstPtr cloud;                             ///< downsampled, own coordinates
    std::shared_ptr<const std::vector<float>> weights; ///< null without a model
    Eigen::Matrix4d odometry_pose = Eigen::Matrix4d::Identity(); ///< T_0_k
    double path = 0.0;      ///< odometry path length from frame 0 to here, metres
    ScanContext descriptor; ///< empty without loop closure
  };

  MappingOptions options;
  odometry::Odometry<pcl::PointXYZI> odometry;
  ScanContextDatabase descriptors;
  PoseGraph graph;
  std::vector<Keyframe> keyframes;
  std::vector<LoopRecord> loops;
  std::size_t accepted = 0;
  std::size_t unsolved = 0;  ///< accepted loops not yet in a solve
  std::size_t solved_at = 0; ///< the newest keyframe at the last solve
  std::size_t outside_search_radius = 0;
  MappingTimes times;
  /** The loop verification (its own registration: the odometry's keeps its map). */
  LoopVerifier verifier;

  void addKeyframe(const odometry::FrameRecord& record);
  LoopRecord verify(std::size_t query, std::size_t match, const ScanContext::Match& m);
  void solve();
  /** The candidate and its neighbouring keyframes (none newer than the query minus half
   * the minimum separation) in the candidate's coordinates, voxelised. */
  Cloud::Ptr submap(std::size_t match, std::size_t query) const;
};

} // namespace mapping
} // namespace pcl_wgicp
