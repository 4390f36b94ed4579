/**
 * Lidar mapping with loop closure: scan-to-map odometry, Scan Context loop candidates
 * verified by the weighted GICP, and a pose graph over keyframes solved with Ceres.
 *
 *   pcl_wgicp::mapping::MappingOptions options;   // scan-to-map, loops on
 *   pcl_wgicp::mapping::Mapper mapper(options);
 *   for (each scan) mapper.addFrame(scan);
 *   mapper.optimize();                            // the final pose graph solve
 *   PoseVector poses = mapper.getPoses();         // after loop closure
 *   auto map = mapper.buildMap(0.5);              // voxelised, with weights
 *
 * Per frame (Mapper::addFrame):
 *   1. odometry     odometry::Odometry in scan-to-map mode (local map of the recent
 *                   keyframes, constant-velocity guess, optional weights/rejection)
 *   2. keyframe     a keyframe of the odometry becomes a pose-graph node; the edge from
 *                   the previous keyframe carries the odometry's relative pose and the
 *                   registration's final Hessian as information
 *   3. candidates   its Scan Context is compared with those of keyframes at least
 *                   min_frame_separation frames older: the database's best matches
 *                   (ring-key preselection) and the keyframes the current estimate
 * places nearest; the best within the descriptor distance go on, if the estimate puts
 * them within the search radius
 *   4. verification the keyframe is registered against the candidate's submap (the
 *                   candidate and its neighbouring keyframes, in the candidate's
 *                   coordinates) from two guesses, the graph's estimate and the
 *                   descriptor's yaw; accepted only when it converged, the overlap is
 *                   large, the translation is well constrained and the correction it
 *                   implies is within what odometry drift can explain
 *   5. graph        an accepted loop adds a robust (Cauchy) edge; the graph is solved
 *                   when the loop moves its keyframe noticeably, or every few keyframes
 *
 * Poses are T_0_i, frame 0's coordinates, as in odometry::Odometry. Not thread-safe.
 */
#pragma once

#include <pcl_wgicp/core/types.h>
#include <pcl_wgicp/io/sequence.h>
#include <pcl_wgicp/mapping/loop_verifier.h>
#include <pcl_wgicp/mapping/scan_context.h>
#include <pcl_wgicp/odometry/odometry.h>
#include <pcl_wgicp/point_types.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace mapping
{

/** \brief Everything Mapper is parameterised by. */
struct MappingOptions {
  /** \brief Scan-to-map odometry: the local map of the last 10 keyframes, a keyframe
   * every metre or 10 degrees. */
  MappingOptions()
  {
    odometry.local_map_keyframes = 10;
  }
  /** \brief The odometry (scan-to-map when local_map_keyframes > 0). WGICP only. */
  odometry::OdometryOptions odometry;
  /** \brief Loop closure. */
  LoopClosureOptions loops;
  /** \brief Edge information = information_scale × the registration's final Hessian.
   * The Hessian's scale is that of the normalised covariances (ARCHITECTURE.md §4), not
   * of metres; 0.1 puts the median whitened residual of true loop edges near 0.35 on
   * the simulated KITTI 06 loop (docs/MAPPING.md), inside the robust loss's quadratic
   * part, so true loops count fully and a loop several times less consistent is
   * discounted. Default 0.1. */
  double information_scale = 0.1;
  /** \brief Cauchy scale of loop edges on the whitened residual. Default 1. */
  double robust_scale = 1.0;
  /** \brief Pose-graph solver iterations. Default 50. */
  int graph_iterations = 50;
  /** \brief An accepted loop triggers a solve when it moves its keyframe by more than
   * this (metres), or when solve_interval keyframes passed since the last solve; other
   * loops wait for the next solve (or optimize()). Defaults 0.25 m and 10. */
  double solve_correction = 0.25;
  std::size_t solve_interval = 10;
};

/** \brief Milliseconds spent per stage, summed over all frames. */
struct MappingTimes {
  double odometry = 0.0;     ///< odometry::Odometry::addFrame
  double descriptor = 0.0;   ///< Scan Context and the database query
  double verification = 0.0; ///< loop registrations and acceptance tests
  double optimisation = 0.0; ///< pose graph solves
};

/** \brief How well the solved graph's edges agree with their measurements: the
 * whitened residual sqrt(rᵀ I r) of each edge (r as in mapping/pose_graph.h), median
 * per kind. Values near 1 mean the information scale matches the edges' real scatter.
 */
struct GraphResiduals {
  double odometry_median = 0.0; ///< consecutive keyframes
  double loop_median = 0.0;     ///< accepted loops (0 without)
};

/** \brief Scan-to-map odometry, loop closure and a pose graph; see the file comment. */
class Mapper
{
public:
  using Cloud = pcl::PointCloud<pcl::PointXYZI>;
  using MapCloud = pcl::PointCloud<PointXYZIW>;

  /** \throws odometry::OdometryError for bad odometry options, std::invalid_argument
   * for bad loop or graph options */
  explicit Mapper(const MappingOptions& options);
  ~Mapper();
  Mapper(const Mapper&) = delete;
  Mapper& operator=(const Mapper&) = delete;

  /** \brief Run one scan through the stages of the file comment.
   * \param[in] times per-point times for deskewing, as odometry::Odometry::addFrame
   * (null: from the azimuth)
   * \throws odometry::OdometryError as odometry::Odometry::addFrame */
  const odometry::FrameRecord& addFrame(const Cloud::ConstPtr& scan,
                                        std::shared_ptr<const std::vector<float>> times
                                        = nullptr);

  /** \brief Solve the pose graph once more (call after the last frame). */
  void optimize();

  /** \brief Frames so far. */
  std::size_t size() const;

  /** \brief Keyframes (pose-graph nodes) so far. */
  std::size_t numKeyframes() const;

  /** \brief The odometry's poses T_0_i, before loop closure. */
  PoseVector getOdometryPoses() const;

  /** \brief The poses after loop closure: each frame moves with its keyframe. */
  PoseVector getPoses() const;

  /** \brief The frame index of each keyframe. */
  std::vector<std::size_t> getKeyframeFrames() const;

  /** \brief Every verified candidate, accepted or not, in order. */
  const std::vector<LoopRecord>& getLoops() const;

  /** \brief Number of accepted loops. */
  std::size_t numAcceptedLoops() const;

  /** \brief Descriptor candidates not verified because the current estimate puts them
   * too far away (LoopClosureOptions::max_search_radius). */
  std::size_t numCandidatesOutsideSearchRadius() const;

  /** \brief The whitened residuals of the graph's edges at the current poses. */
  GraphResiduals getGraphResiduals() const;

  /** \brief Time per stage so far. */
  const MappingTimes& getTimes() const;

  /** \brief The odometry's per-frame records. */
  const std::vector<odometry::FrameRecord>& getRecords() const;

  /** \brief True when the frames carried weights (a model was given). */
  bool hasWeights() const;

  /** \brief The global map: every keyframe's downsampled scan at its pose after loop
   * closure, one centroid per voxel of side voxel metres (x, y, z, intensity and
   * weight averaged; weight 1 without a model). \throws std::invalid_argument for
   * voxel <= 0 */
  MapCloud::Ptr buildMap(double voxel) const;

  /** \brief The options in use. */
  const MappingOptions& getOptions() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace mapping
} // namespace pcl_wgicp
