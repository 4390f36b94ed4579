/*
 * pcl_wgicp — odometry error metrics.
 *
 * All functions take two trajectories of equal length in KITTI convention (pose of
 * frame i in frame 0's coordinates, p_0 = T_i · p_i): the reference ("ground truth")
 * first, the estimate second. Mismatched lengths throw std::invalid_argument.
 *
 * The drift metrics reproduce the KITTI odometry devkit
 * (devkit/cpp/evaluate_odometry.cpp):
 * - trajectory distances accumulate ‖t_i − t_{i−1}‖ of the reference in float;
 * - first frames every step_size = 10 frames; for each segment length L, the last frame
 * is the first i with dist[i] > dist[first] + L (segments that do not fit are skipped);
 * - Δ_ref = T_ref,f⁻¹ T_ref,l, Δ_est = T_est,f⁻¹ T_est,l,
 *   E = Δ_est⁻¹ Δ_ref; translation error ‖t(E)‖ / L, rotation error
 *   acos(clamp((trace(R(E)) − 1)/2, −1, 1)) / L, both in float as the devkit does;
 * - t_rel and r_rel are the plain means over all segment errors (every length, every
 * start), reported as percent and degrees per 100 m.
 */
#pragma once

#include <pcl_wgicp/io/sequence.h>

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace pcl_wgicp
{

/** \brief The error of one segment, as the devkit's `errors` struct. */
struct SegmentError {
  std::size_t first_frame = 0;    ///< index of the segment's first frame
  std::size_t last_frame = 0;     ///< index of its last frame
  double length = 0.0;            ///< nominal segment length L, metres
  double rotation_error = 0.0;    ///< rotation error over L, radians per metre
  double translation_error = 0.0; ///< translation error over L, metres per metre
  double speed = 0.0; ///< L / (0.1 s · frames), m/s, assuming 10 Hz as the devkit
};

/** \brief Mean drift over a set of segments. NaN (and num_segments = 0) when no segment
 * fits. */
struct DriftMetrics {
  double translation_percent = 0.0;   ///< t_rel, %
  double rotation_deg_per_100m = 0.0; ///< r_rel, degrees per 100 m
  std::size_t num_segments = 0;       ///< number of segment errors averaged
};

/** \brief Summary statistics of a list of errors (NaN fields for an empty list). */
struct ErrorSummary {
  double mean = 0.0;
  double median = 0.0;
  double rmse = 0.0;
  double max = 0.0;
  std::size_t count = 0;
};

/** \brief Per-frame relative pose errors of consecutive frames i−1 → i (i = 1 … n−1).
 */
struct RelativePoseErrors {
  std::vector<double> translation_m; ///< ‖t(E_i)‖, metres
  std::vector<double> rotation_deg;  ///< angle of R(E_i), degrees
};

/** \brief How the estimate is aligned to the reference before the ATE is computed. */
enum class AteAlignment {
  NONE, ///< compare positions as they are (both trajectories start at the identity)
  RIGID ///< first apply the least-squares rotation + translation (Umeyama, no scale)
};

/** \brief The devkit's segment lengths: 100, 200, …, 800 m. */
std::vector<double> kittiSegmentLengths();

/** \brief Short segments for short sequences: 5, 10, …, 50 m. */
std::vector<double> shortSegmentLengths();

/** \brief Cumulative path length of a trajectory, float accumulation as in the devkit.
 */
std::vector<float> trajectoryDistances(const PoseVector& poses);

/** \brief The devkit's lastFrameFromSegmentLength: first i ≥ first_frame with
 * dist[i] > dist[first_frame] + length, or −1 when there is none.
 */
long lastFrameFromSegmentLength(const std::vector<float>& dist,
                                std::size_t first_frame,
                                float length);

/** \brief The devkit's calcSequenceErrors with caller-given segment lengths and step.
 * \param[in] reference reference poses (distances are measured on these)
 * \param[in] estimate estimated poses, same length
 * \param[in] lengths segment lengths in metres (devkit: kittiSegmentLengths())
 * \param[in] step_size frames between segment starts (devkit: 10)
 */
std::vector<SegmentError> computeSegmentErrors(const PoseVector& reference,
                                               const PoseVector& estimate,
                                               const std::vector<double>& lengths,
                                               std::size_t step_size = 10);

/** \brief Mean of segment errors as the devkit's saveStats (float sums), in % and °/100
 * m. */
DriftMetrics averageSegmentErrors(const std::vector<SegmentError>& errors);

/** \brief KITTI t_rel / r_rel exactly as the devkit: segments of 100 … 800 m, step 10.
 */
DriftMetrics computeKittiDrift(const PoseVector& reference, const PoseVector& estimate);

/** \brief The same definition over caller-given (e.g. 5 … 50 m) segments. */
DriftMetrics computeSegmentDrift(const PoseVector& reference,
                                 const PoseVector& estimate,
                                 const std::vector<double>& lengths,
                                 std::size_t step_size = 10);

/** \brief The error of one (relative) pose against its reference. */
struct PoseError {
  double translation_m = 0.0; ///< ‖t(E)‖, metres
  double rotation_deg = 0.0;  ///< angle of R(E), degrees
};

/** \brief Error E = T_ref⁻¹ T_est of an estimated pose against its reference (both
 * rigid); the one relative-pose-error formula of the project (odometry, evaluation,
 * training).
 */
PoseError computePoseError(const Eigen::Matrix4d& reference,
                           const Eigen::Matrix4d& estimate);

/** \brief Relative pose error of each pair of consecutive frames:
 * E_i = (T_ref,i−1⁻¹ T_ref,i)⁻¹ (T_est,i−1⁻¹ T_est,i) (computePoseError of the steps).
 */
RelativePoseErrors computeRelativePoseErrors(const PoseVector& reference,
                                             const PoseVector& estimate);

/** \brief Absolute trajectory error: RMSE of position differences (metres), after the
 * chosen alignment of the estimate onto the reference (default: rigid, Umeyama without
 * scale).
 */
double computeAbsoluteTrajectoryError(const PoseVector& reference,
                                      const PoseVector& estimate,
                                      AteAlignment alignment = AteAlignment::RIGID);

/** \brief Mean, median, RMSE and maximum of a list of errors. */
ErrorSummary summarizeErrors(const std::vector<double>& errors);

/** \brief A paired difference a_i - b_i over matched items (e.g. the RPE of two
 * methods on the same frame pairs): mean, median and the 95 % percentile bootstrap
 * interval of the mean (resampling the pairs). NaN fields when no pair is finite. */
struct PairedDifference {
  double mean = 0.0, median = 0.0;
  double low = 0.0, high = 0.0; ///< 2.5 % and 97.5 % bootstrap percentiles of the mean
  std::size_t count = 0;        ///< pairs with both values finite
  /** \brief The interval excludes zero: a measured difference. */
  bool excludesZero() const
  {
    return low > 0.0 || high < 0.0;
  }
};

/** \brief The paired difference of a and b (pairs where either is non-finite are
 * left out), with `resamples` bootstrap resamples from a fixed seed (deterministic).
 * \throws std::invalid_argument when a and b differ in length or resamples < 1 */
PairedDifference pairedDifference(const std::vector<double>& a,
                                  const std::vector<double>& b,
                                  int resamples = 10000,
                                  unsigned seed = 1);

} // namespace pcl_wgicp
