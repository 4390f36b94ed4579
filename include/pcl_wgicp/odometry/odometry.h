/**
 * Lidar odometry, frame-to-frame or scan-to-map: a frame in, its pose out.
 *
 * Every frame goes through the same stage sequence (Odometry::addFrame):
 *   1. deskew         optional (OdometryOptions::deskew): every point moved to the
 *                      scan's reference time with the constant-velocity motion
 *                      (core/deskew.h), before the downsampling
 *   2. downsample     voxel grid (OdometryOptions::voxel_size)
 *   3. weights        optional PointWeightEstimation: covariances and per-point weights
 *   4. guess          constant velocity: the previous frame's relative motion
 *   5. register       source = this frame; target = the previous frame
 *                      (frame-to-frame), or the local map (scan-to-map)
 *   6. keep           frame-to-frame: the frame, its covariances and weights become
 *                      the next target without recomputation; scan-to-map: a frame
 *                      that moved far enough from the last keyframe becomes a
 *                      keyframe, and the local map is rebuilt from the last
 *                      local_map_keyframes keyframes (in frame 0's coordinates,
 *                      voxelised; its covariances are computed once per rebuild)
 * Frames prepared by the caller (downsampled, covariances, weights, e.g. from
 * train::computeCloudFeatures) enter at stage 4 through addPreparedFrame.
 * Every frame leaves a FrameRecord: pose, relative pose, guess, per-stage times,
 * iterations, convergence and point count.
 *
 * Instantiated for (pcl::PointXYZ, double) and (pcl::PointXYZI, float).
 */
#pragma once

#include <pcl_wgicp/core/deskew.h>
#include <pcl_wgicp/core/types.h>
#include <pcl_wgicp/io/sequence.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <Eigen/Core>
#include <Eigen/StdVector>

#include <cstddef>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace core
{
class KdTree;
} // namespace core

namespace odometry
{

/** \brief The odometry's one exception type (bad frames, bad options). */
class OdometryError : public std::runtime_error
{
public:
  using std::runtime_error::runtime_error;
};

/** \brief Which registration aligns consecutive frames. */
enum class RegistrationMethod {
  WGICP,   ///< pcl_wgicp::WeightedGeneralizedIterativeClosestPoint (weights, reuse)
  PCL_GICP ///< pcl::GeneralizedIterativeClosestPoint as users run it (the baseline)
};

/** \brief Everything the pipeline is parameterised by. */
struct OdometryOptions {
  /** \brief Registration of consecutive frames. Default WGICP. */
  RegistrationMethod method = RegistrationMethod::WGICP;
  /** \brief Voxel-grid leaf size in metres; 0 uses addFrame's clouds as they are.
   * Default 0.5. */
  double voxel_size = 0.5;
  /** \brief Frames with fewer points (after downsampling) are refused. Default 30. */
  std::size_t min_points = 30;
  /** \brief Covariance neighbourhood k (setCorrespondenceRandomness). Default 20. */
  int covariance_neighbours = 20;
  /** \brief Target neighbours per source point k_d: 1 = hard GICP. Default 1. */
  int soft_correspondences = 1;
  /** \brief Soft-correspondence scale tau, metres. Default 1 (the registration's). */
  double soft_scale = 1.0;
  /** \brief Maximum correspondence distance, metres. Default 1.5. */
  double max_correspondence_distance = 1.5;
  /** \brief Fraction of the lowest-weighted points dropped per cloud. Default 0. */
  double rejection_ratio = 0.0;
  /** \brief Adaptive rejection: also drop the points weighted below this
   * (setRejectionThreshold), in [0, 1); 0 = off. Default 0. */
  double rejection_threshold = 0.0;
  /** \brief Motion prior weight alpha around the constant-velocity guess
   * (setMotionPrior); 0 = off. WGICP only. Default 0. */
  double motion_prior = 0.0;
  /** \brief Threads of the registration and the estimator; 0 = all cores. */
  int threads = 0;
  /** \brief Weight-network model (file or name) for PointWeightEstimation in addFrame;
   * empty = no weights. WGICP only. */
  std::string model;
  /** \brief Scan-to-map: the number of recent keyframes the local map is made of;
   * 0 = frame-to-frame (the previous frame is the target). Weights and rejection apply
   * to the scan; the map is unweighted. Default 0. */
  int local_map_keyframes = 0;
  /** \brief A frame becomes a keyframe (FrameRecord::keyframe; scan-to-map: it joins
   * the local map) when it is at least this far (metres) from the last keyframe, or
   * turned by keyframe_angle_deg. Frame 0 is one. Default 1. */
  double keyframe_distance = 1.0;
  /** \brief The keyframe rotation threshold, degrees. Default 10. */
  double keyframe_angle_deg = 10.0;
  /** \brief Deskew raw spinning-lidar scans (stage 1) with the previous frame's motion
   * (the constant-velocity guess). Frames 0 and 1 are registered raw to learn the first
   * motion, then once more deskewed with it (addFrame only; prepared frames are not
   * deskewed). Only for scans that are distorted (raw KITTI scans, the simulator's
   * with sweep_period > 0; looksLikeSpinningSweep tells a raw revolution). Default
   * false. */
  bool deskew = false;
  /** \brief Deskewing passes per frame, 1 or 2. With 2, a frame deskewed with the
   * constant-velocity motion is registered, deskewed again with the motion just
   * registered for it, and registered once more (the motion during the sweep is then
   * the frame's own, as KISS-ICP and CT-ICP refine it; about twice the registration
   * time). Default 1. */
  int deskew_passes = 1;
  /** \brief The lidar's timing for deskewing (default: KITTI's HDL-64E, 0.1 s,
   * clockwise from the back, reference when facing forward). */
  core::SweepModel sweep;
  /** \brief Seconds between consecutive frames' reference times (deskewing).
   * Default 0.1. */
  double frame_period = 0.1;
};

/** \brief A frame ready for registration (stages 1-3 done). */
template <typename PointT> struct PreparedFrame {
  using Cloud = pcl::PointCloud<PointT>;
  using Covariances
      = std::vector<Eigen::Matrix3d, Eigen::aligned_allocator<Eigen::Matrix3d>>;
  /** \brief The (downsampled) cloud. */
  typename Cloud::ConstPtr cloud;
  /** \brief GICP covariances indexed like the cloud; null = the registration computes
   * them (once: they are kept for the frame's turn as target). */
  std::shared_ptr<Covariances> covariances;
  /** \brief A kd-tree over the cloud (PointWeightEstimation's); null = the
   * registration builds one (once: it is kept for the frame's turn as target). */
  std::shared_ptr<const core::KdTree> tree;
  /** \brief Per-point weights in [0, 1] indexed like the cloud; null = unweighted. */
  std::shared_ptr<const std::vector<float>> weights;
};

/** \brief Milliseconds spent in each stage of one frame. */
struct StageTimes {
  double deskew = 0.0;         ///< motion compensation
  double downsample = 0.0;     ///< voxel grid
  double neighbourhoods = 0.0; ///< neighbourhoods and covariances, when timed apart
  double network = 0.0;        ///< weight estimation (PointWeightEstimation: with its
                               ///< neighbourhoods and covariances)
  double registration = 0.0;   ///< setting up and aligning (covariances computed there
                               ///< when none were given; scan-to-map: with the new
                               ///< map's covariances after a keyframe)
  double map = 0.0;            ///< scan-to-map: rebuilding the local map (keyframes)
};

/** \brief What the pipeline did with one frame. */
struct FrameRecord {
  std::size_t index = 0;                                  ///< frame number, from 0
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();     ///< T_0_i (p_0 = T p_i)
  Eigen::Matrix4d relative = Eigen::Matrix4d::Identity(); ///< T_{i-1}_i, registered
  Eigen::Matrix4d guess = Eigen::Matrix4d::Identity();    ///< initial T_{i-1}_i
  StageTimes ms;                                          ///< per-stage times
  int iterations = 0;     ///< registration iterations (0 for the first frame)
  bool converged = true;  ///< registration converged (true for the first frame)
  std::size_t points = 0; ///< points of the registered (downsampled) cloud
  /** \brief The frame became a keyframe (OdometryOptions::keyframe_distance; frame 0
   * always does). */
  bool keyframe = false;
  /** \brief The registration's final Hessian (WGICP; zero for pcl::GICP and frame 0),
   * order (rx, ry, rz, tx, ty, tz), for a left perturbation of the pose in frame 0's
   * coordinates, T_0_i <- Exp(xi) T_0_i, in both modes. */
  core::Matrix6d hessian = core::Matrix6d::Zero();
};

/** \brief Frame-to-frame odometry with a constant-velocity guess; see the file comment.
 * Not thread-safe. */
template <typename PointT, typename Scalar = float> class Odometry
{
public:
  using Cloud = pcl::PointCloud<PointT>;
  using Frame = PreparedFrame<PointT>;

  /** \throws OdometryError for options out of range */
  explicit Odometry(const OdometryOptions& options);
  ~Odometry();
  Odometry(const Odometry&) = delete;
  Odometry& operator=(const Odometry&) = delete;

  /** \brief Run a raw frame through every stage.
   * \throws OdometryError for a null cloud or fewer than min_points points after
   *         downsampling (no pose is produced) */
  const FrameRecord& addFrame(const typename Cloud::ConstPtr& scan);

  /** \brief As addFrame(scan), deskewing (OdometryOptions::deskew) by per-point times
   * instead of the azimuth: seconds relative to the sweep's middle, indexed like the
   * scan (core::sweepTimesFromStamps turns a driver's time field into them). Null or
   * empty: the azimuth. \throws OdometryError also for times not sized like the scan */
  const FrameRecord& addFrame(const typename Cloud::ConstPtr& scan,
                              std::shared_ptr<const std::vector<float>> times);

  /** \brief Register a prepared frame from the constant-velocity guess. \throws as
   * addFrame */
  const FrameRecord& addPreparedFrame(const Frame& frame);

  /** \brief Register a prepared frame from the caller's guess T_{i-1}_i (ignored for
   * the first frame). \throws as addFrame */
  const FrameRecord& addPreparedFrame(const Frame& frame, const Eigen::Matrix4d& guess);

  /** \brief Forget every frame: the next one is frame 0 at the identity. */
  void reset();

  /** \brief One record per frame so far. */
  const std::vector<FrameRecord>& getRecords() const
  {
    return records_;
  }

  /** \brief The poses T_0_i of the frames so far. */
  PoseVector getPoses() const;

  /** \brief The last frame as it was registered: the downsampled cloud, its
   * covariances (once computed) and weights. Empty before the first frame. */
  const Frame& getLastFrame() const;

  /** \brief The options in use. */
  const OdometryOptions& getOptions() const
  {
    return options_;
  }

private:
  struct Impl;

  /** Stages 1-3: deskew, downsample, estimate weights and covariances. */
  Frame prepare(const typename Cloud::ConstPtr& scan,
                const std::vector<float>* times,
                StageTimes& ms,
                const Eigen::Matrix4d* motion = nullptr);
  /** The registration of stage 5 alone (nothing kept): fills the record's guess,
   * relative and pose, convergence, iterations and Hessian. */
  void align(const Frame& frame, const Eigen::Matrix4d& guess, FrameRecord& record);

  /** Stages 4-6 with the given guess. */
  const FrameRecord&
  track(const Frame& frame, const Eigen::Matrix4d& guess, StageTimes ms);

  /** Stage 6: the frame (with the covariances the registration used) becomes the
   * next target. */
  void keepAsTarget(const Frame& frame);

  /** Stage 6: the frame at pose T_0_i is a keyframe (far enough from the last one). */
  bool isKeyframe(const Eigen::Matrix4d& pose) const;

  /** Stage 6, scan-to-map: the keyframe joins the local map, which is rebuilt. */
  void updateLocalMap(const Frame& frame, const Eigen::Matrix4d& pose, StageTimes& ms);

  std::unique_ptr<Impl> impl_;
  OdometryOptions options_;
  std::vector<FrameRecord> records_;
};

/** \brief Whether a cloud looks like one raw revolution of a spinning lidar in its own
 * sensor frame (what deskewing is for): at least 10 000 finite points, and the azimuths
 * of those farther than 1 m from the sensor fill at least 350 of the 360 one-degree
 * sectors around it. A cut-out, a scan in another frame or a sparse cloud is not one.
 * The programs' `-deskew auto` deskews a sequence when its first frame is one.
 * Instantiated for pcl::PointXYZ and pcl::PointXYZI. */
template <typename PointT>
bool looksLikeSpinningSweep(const pcl::PointCloud<PointT>& cloud);

} // namespace odometry
} // namespace pcl_wgicp
