/**
 * Loop verification: is a scan really taken at a place of the map seen before?
 *
 * The query scan (its own coordinates) is registered against the candidate's submap
 * (the candidate's coordinates) with the weighted GICP, coarse then fine, from each
 * guess of T_match_query in turn (stopping at the first that passes the test); the
 * alignment with the largest overlap is kept. It
 * is accepted only when
 *   - the registration converged,
 *   - at least min_overlap of the scan's points have a submap point within
 *     inlier_distance (a wrong place leaves most points without a partner),
 *   - the smallest eigenvalue of the translational block of the final Hessian per
 *     scan point is at least min_translation_information (a corridor, where the
 *     translation along it is free, is refused: it cannot fix that component), and
 *   - the pose it implies is within max_correction_absolute + max_correction_ratio ×
 *     (path length between the two) of the first guess (the current estimate): odometry
 *     does not drift more than that, so a larger jump means a look-alike place.
 */
#pragma once

#include <pcl_wgicp/core/types.h>
#include <pcl_wgicp/mapping/scan_context.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace mapping
{

/** \brief Loop detection and the acceptance test. */
struct LoopClosureOptions {
  /** \brief Detect loops at all. Default true. */
  bool enabled = true;
  /** \brief The place descriptor. */
  ScanContextParameters descriptor;
  /** \brief Candidates need a Scan Context distance at most this. Default 0.3. */
  double max_descriptor_distance = 0.3;
  /** \brief Candidates verified per keyframe, best descriptor distance first.
   * Default 2. */
  std::size_t candidates = 2;
  /** \brief Besides the database's best matches, the descriptors of this many older
   * keyframes that the current estimate places nearest (within the search radius) are
   * compared too. Default 30. */
  std::size_t spatial_candidates = 30;
  /** \brief A candidate is at least this many frames older than the keyframe.
   * Default 50. */
  std::size_t min_frame_separation = 50;
  /** \brief Keyframes on either side of the candidate that make its submap.
   * Default 3. */
  int submap_keyframes = 3;
  /** \brief Maximum correspondence distance of the coarse verification stage, metres
   * (the guesses may be metres off). Default 4. */
  double coarse_correspondence_distance = 4.0;
  /** \brief Maximum correspondence distance of the fine stage, metres. Default 1. */
  double fine_correspondence_distance = 1.0;
  /** \brief A scan point is an inlier when the submap has a point this close after
   * alignment, metres. Default 0.5. */
  double inlier_distance = 0.5;
  /** \brief Accept only with at least this fraction of inliers. Default 0.6. */
  double min_overlap = 0.6;
  /** \brief Accept only when the smallest eigenvalue of the translational block of the
   * final Hessian, divided by the number of scan points used, is at least this: a loop
   * in a corridor (translation along it unconstrained) is refused. Default 0.2. */
  double min_translation_information = 0.2;
  /** \brief Accept only when the loop moves the keyframe (against the graph's current
   * estimate) by at most max_correction_absolute + max_correction_ratio × the path
   * length between the two keyframes, metres: more than odometry can drift means a
   * wrong place. Defaults 3 m and 0.05. */
  double max_correction_absolute = 3.0;
  double max_correction_ratio = 0.05;
  /** \brief Only candidates that the current estimate places within this distance
   * (metres) plus the correction bound of the keyframe are verified: a place the
   * odometry puts 100 m away cannot be the same place, and skipping it saves a
   * registration. Default 10. */
  double max_search_radius = 10.0;
};

/** \brief One verified loop candidate. */
struct LoopRecord {
  std::size_t query = 0;                ///< frame of the new keyframe
  std::size_t match = 0;                ///< frame of the older keyframe
  double descriptor_distance = 1.0;     ///< Scan Context distance
  double yaw_deg = 0.0;                 ///< the descriptor's yaw estimate
  double overlap = 0.0;                 ///< inlier fraction after verification
  double translation_information = 0.0; ///< see LoopClosureOptions
  double correction = 0.0;              ///< metres the loop moves the query keyframe
  double allowed_correction = 0.0;      ///< the bound it was tested against
  bool converged = false;               ///< the verification registration converged
  bool accepted = false;                ///< became a pose-graph edge
  std::string reason;                   ///< why it was refused (empty when accepted)
  Eigen::Matrix4d relative = Eigen::Matrix4d::Identity(); ///< T_match_query
};

/** \brief Registers a scan against a candidate submap and applies the acceptance
 * test of the file comment. Not thread-safe. */
class LoopVerifier
{
public:
  using Cloud = pcl::PointCloud<pcl::PointXYZI>;
  using Guesses
      = std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>>;

  /** \param[in] options the acceptance test and the registration distances
   * \param[in] threads registration threads (0 = all cores)
   * \param[in] covariance_neighbours k of the covariances (default 20) */
  explicit LoopVerifier(const LoopClosureOptions& options,
                        int threads = 0,
                        int covariance_neighbours = 20);
  ~LoopVerifier();
  LoopVerifier(const LoopVerifier&) = delete;
  LoopVerifier& operator=(const LoopVerifier&) = delete;

  /** \brief Verify one candidate.
   * \param[in] query the new scan, its own coordinates (downsampled)
   * \param[in] submap the candidate's submap, the candidate's coordinates
   * \param[in] guesses guesses of T_match_query, the current estimate first (the
   * correction is measured from it); at least one
   * \param[in] path_length metres travelled between the two scans (for the bound)
   * \return the record (query and match frame numbers left 0, descriptor fields
   * untouched); relative holds T_match_query
   * \throws std::invalid_argument without guesses or with an empty cloud */
  LoopRecord verify(const Cloud::ConstPtr& query,
                    const Cloud::ConstPtr& submap,
                    const Guesses& guesses,
                    double path_length);

  /** \brief The final Hessian of the kept alignment of the last verify() (order rx, ry,
   * rz, tx, ty, tz; left perturbation of T_match_query): the loop edge's information,
   * up to a scale. */
  const core::Matrix6d& getHessian() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace mapping
} // namespace pcl_wgicp
