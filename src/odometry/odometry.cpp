// Lidar odometry, frame-to-frame or scan-to-map (odometry/odometry.h); a frame's stages
// 1-3 are frame_preparation.cpp's.

// GCC 12 at -O3 reports a false -Warray-bounds inside Eigen's SSE loads when PCL's own
// GICP (its SVD transformation estimation) is instantiated; it is not in this file's
// code.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <pcl_wgicp/common/stopwatch.h>
#include <pcl_wgicp/odometry/odometry.h>

#include <pcl_wgicp/core/angles.h>
#include <pcl_wgicp/core/se3.h>

#include <pcl_wgicp/pcl_gicp.h>
#include <pcl_wgicp/point_weight_estimation.h>
#include <pcl_wgicp/wgicp.h>

#include "check_options.h"
#include "frame_preparation.h"
#include "local_map.h"

#include <pcl/common/io.h>

#include <algorithm>
#include <cmath>
#include <type_traits>
#include <utility>

namespace pcl_wgicp
{
namespace odometry
{

namespace
{

using common::Clock;
using common::msSince;

/** A registration that tells how many iterations its last alignment took. */
template <typename Base> class CountingRegistration : public Base
{
public:
  int iterations() const
  {
    return this->nr_iterations_;
  }
};

enum class Side { Source, Target };

/** The frame's cloud, and the covariances, kd-tree and weights it brings, become the
 * registration's source or target. */
template <typename Registration, typename Frame>
void
handOver(Registration& reg, const Frame& frame, Side side)
{
  const bool source = side == Side::Source;
  source ? reg.setInputSource(frame.cloud) : reg.setInputTarget(frame.cloud);
  if (frame.covariances)
    source ? reg.setSourceCovariances(frame.covariances)
           : reg.setTargetCovariances(frame.covariances);
  if (frame.tree)
    source ? reg.setSourceSearchTree(frame.tree) : reg.setTargetSearchTree(frame.tree);
  if (frame.weights)
    source ? reg.setSourceWeights(*frame.weights)
           : reg.setTargetWeights(*frame.weights);
}

/** The pcl::GICP baseline runs on the points' coordinates, which are all it reads: one
 * instantiation of PCL's GICP (its compile is costly) serves every point type. */
using PclGicp = CountingRegistration<
    pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>>;

template <typename PointT>
pcl::PointCloud<pcl::PointXYZ>::ConstPtr
coordinates(const typename pcl::PointCloud<PointT>::ConstPtr& cloud)
{
  if constexpr (std::is_same_v<PointT, pcl::PointXYZ>) {
    return cloud;
  } else {
    pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
    pcl::copyPointCloud(*cloud, *xyz);
    return xyz;
  }
}

} // namespace

template <typename PointT, typename Scalar> struct Odometry<PointT, Scalar>::Impl {
  CountingRegistration<WeightedGeneralizedIterativeClosestPoint<PointT, PointT, Scalar>>
      wgicp;
  std::unique_ptr<PclGicp> pcl_gicp;
  std::unique_ptr<PointWeightEstimation<PointT>> estimator;
  Eigen::Matrix4d velocity = Eigen::Matrix4d::Identity();
  /** Scan-to-map: the recent keyframes and the local map built from them. */
  LocalMap<PointT> local_map;
  /** The frame registered last. */
  Frame last;
  /** Deskewing: the motion is known (from the first registration on), and the raw
   * scans of frames 0 and 1 until then. */
  bool motion_known = false;
  std::vector<
      std::pair<typename Cloud::ConstPtr, std::shared_ptr<const std::vector<float>>>>
      first_raw;
  /** The pose T_0_k of the last keyframe. */
  Eigen::Matrix4d last_keyframe = Eigen::Matrix4d::Identity();
};

template <typename PointT, typename Scalar>
Odometry<PointT, Scalar>::Odometry(const OdometryOptions& options)
    : impl_(new Impl), options_(options)
{
  checkOptions(options_);
  impl_->local_map
      = LocalMap<PointT>(options_.local_map_keyframes, options_.voxel_size);
  auto& reg = impl_->wgicp;
  reg.setNumberOfThreads(static_cast<unsigned int>(options_.threads));
  reg.setCorrespondenceRandomness(options_.covariance_neighbours);
  reg.setSoftCorrespondences(options_.soft_correspondences);
  reg.setSoftCorrespondenceScale(options_.soft_scale);
  reg.setMaxCorrespondenceDistance(options_.max_correspondence_distance);
  reg.setRejectionRatio(options_.rejection_ratio);
  reg.setRejectionThreshold(options_.rejection_threshold);
  reg.setMotionPrior(options_.motion_prior);
  if (options_.method == RegistrationMethod::PCL_GICP) {
    impl_->pcl_gicp.reset(new PclGicp);
    impl_->pcl_gicp->setMaxCorrespondenceDistance(options_.max_correspondence_distance);
  }
  if (!options_.model.empty()) {
    impl_->estimator.reset(new PointWeightEstimation<PointT>);
    impl_->estimator->setModel(options_.model);
    impl_->estimator->setNumberOfThreads(static_cast<unsigned int>(options_.threads));
  }
}

template <typename PointT, typename Scalar>
Odometry<PointT, Scalar>::~Odometry() = default;

template <typename PointT, typename Scalar>
void
Odometry<PointT, Scalar>::reset()
{
  records_.clear();
  impl_->velocity.setIdentity();
  impl_->local_map.clear();
  impl_->last = Frame();
  impl_->motion_known = false;
  impl_->first_raw.clear();
}

template <typename PointT, typename Scalar>
PoseVector
Odometry<PointT, Scalar>::getPoses() const
{
  PoseVector poses;
  poses.reserve(records_.size());
  for (const FrameRecord& r : records_)
    poses.push_back(r.pose);
  return poses;
}

template <typename PointT, typename Scalar>
const typename Odometry<PointT, Scalar>::Frame&
Odometry<PointT, Scalar>::getLastFrame() const
{
  return impl_->last;
}

template <typename PointT, typename Scalar>
const FrameRecord&
Odometry<PointT, Scalar>::addFrame(const typename Cloud::ConstPtr& scan)
{
  return addFrame(scan, nullptr);
}

template <typename PointT, typename Scalar>
const FrameRecord&
Odometry<PointT, Scalar>::addFrame(const typename Cloud::ConstPtr& scan,
                                   std::shared_ptr<const std::vector<float>> times)
{
  if (times && times->empty())
    times.reset();
  if (scan && times && times->size() != scan->size())
    throw OdometryError("frame " + std::to_string(records_.size()) + ": "
                        + std::to_string(times->size()) + " point times for "
                        + std::to_string(scan->size()) + " points");
  StageTimes ms;
  Frame frame = prepare(scan, times.get(), ms);
  const bool learning_motion = options_.deskew && !impl_->motion_known;
  if (learning_motion)
    impl_->first_raw.push_back({ scan, times });
  Eigen::Matrix4d guess = impl_->velocity;
  if (options_.deskew && impl_->motion_known && options_.deskew_passes > 1
      && !records_.empty()) {
    // Pass 1 registered only to learn this frame's own motion; pass 2 deskews with it
    // and registers from there.
    FrameRecord first_pass;
    align(frame, guess, first_pass);
    if (first_pass.converged) {
      StageTimes again;
      frame = prepare(scan, times.get(), again, &first_pass.relative);
      ms.deskew += again.deskew;
      ms.downsample += again.downsample;
      ms.network += again.network;
      ms.registration += first_pass.ms.registration;
      guess = first_pass.relative;
    }
  }
  const FrameRecord& record = track(frame, guess, ms);
  if (!learning_motion || records_.size() < 2)
    return record;
  // Frames 0 and 1 were registered raw, which gave the first motion estimate. Register
  // them again, deskewed with it, so that frame 2 (deskewed) meets a deskewed target:
  // a deskewed scan against a raw one is off by the whole sweep distortion.
  const Eigen::Matrix4d motion = record.relative;
  const auto raw = impl_->first_raw;
  reset();
  impl_->motion_known = true;
  impl_->velocity = motion;
  for (const auto& s : raw) {
    StageTimes again;
    const Frame f = prepare(s.first, s.second.get(), again);
    track(f, impl_->velocity, again);
  }
  return records_.back();
}

template <typename PointT, typename Scalar>
const FrameRecord&
Odometry<PointT, Scalar>::addPreparedFrame(const Frame& frame)
{
  return track(frame, impl_->velocity, StageTimes());
}

template <typename PointT, typename Scalar>
const FrameRecord&
Odometry<PointT, Scalar>::addPreparedFrame(const Frame& frame,
                                           const Eigen::Matrix4d& guess)
{
  return track(frame, guess, StageTimes());
}

template <typename PointT, typename Scalar>
typename Odometry<PointT, Scalar>::Frame
Odometry<PointT, Scalar>::prepare(const typename Cloud::ConstPtr& scan,
                                  const std::vector<float>* times,
                                  StageTimes& ms,
                                  const Eigen::Matrix4d* motion_override)
{
  FrameInput<PointT> in;
  in.scan = scan;
  in.times = times;
  // Deskewed with the constant-velocity motion once it is known (see addFrame).
  if (options_.deskew && impl_->motion_known)
    in.motion_per_frame = motion_override ? motion_override : &impl_->velocity;
  in.estimator = impl_->estimator.get();
  in.index = records_.size();
  return prepareFrame(in, options_, ms);
}

template <typename PointT, typename Scalar>
const FrameRecord&
Odometry<PointT, Scalar>::track(const Frame& frame,
                                const Eigen::Matrix4d& guess,
                                StageTimes ms)
{
  if (!frame.cloud || frame.cloud->size() < options_.min_points)
    throw OdometryError("frame " + std::to_string(records_.size()) + ": only "
                        + std::to_string(frame.cloud ? frame.cloud->size() : 0)
                        + " points, fewer than " + std::to_string(options_.min_points));
  const std::size_t n = frame.cloud->size();
  if ((frame.covariances && frame.covariances->size() != n)
      || (frame.weights && frame.weights->size() != n))
    throw OdometryError("frame " + std::to_string(records_.size())
                        + ": covariances or weights not indexed like the cloud");
  if (impl_->pcl_gicp && (frame.weights || frame.covariances))
    throw OdometryError(
        "pcl::GeneralizedIterativeClosestPoint takes no covariances or weights");
  FrameRecord record;
  record.index = records_.size();
  record.points = n;
  record.ms = ms;
  const bool to_map = options_.local_map_keyframes > 0;
  if (!records_.empty()) {
    align(frame, guess, record);
    impl_->velocity = record.relative; // the constant-velocity guess of the next frame
  }
  impl_->last = frame;
  // Stage 6.
  record.keyframe = isKeyframe(record.pose);
  if (record.keyframe)
    impl_->last_keyframe = record.pose;
  if (to_map) {
    if (record.keyframe)
      updateLocalMap(frame, record.pose, record.ms);
  } else
    keepAsTarget(frame);
  records_.push_back(record);
  return records_.back();
}

template <typename PointT, typename Scalar>
void
Odometry<PointT, Scalar>::align(const Frame& frame,
                                const Eigen::Matrix4d& guess,
                                FrameRecord& record)
{
  const bool to_map = options_.local_map_keyframes > 0;
  // Stage 4: the guess. Stage 5: register to the previous frame, or to the local map
  // (in frame 0's coordinates: the registration starts from the predicted pose).
  record.guess = guess;
  const Eigen::Matrix4d start
      = to_map ? Eigen::Matrix4d(records_.back().pose * guess) : guess;
  const auto t = Clock::now();
  Eigen::Matrix4d T;
  if (impl_->pcl_gicp) {
    auto& reg = *impl_->pcl_gicp;
    // The target (the previous frame's coordinates, or the local map) is already in
    // place.
    reg.setInputSource(coordinates<PointT>(frame.cloud));
    pcl::PointCloud<pcl::PointXYZ> aligned;
    reg.align(aligned, start.cast<float>());
    record.converged = reg.hasConverged();
    record.iterations = reg.iterations();
    T = reg.getFinalTransformation().template cast<double>();
  } else {
    auto& reg = impl_->wgicp;
    handOver(reg, frame, Side::Source);
    // The target (previous frame, its tree, covariances and weights) is already in
    // place.
    Cloud aligned;
    reg.align(aligned, start.template cast<Scalar>());
    record.converged = reg.hasConverged();
    record.iterations = reg.iterations();
    T = reg.getFinalTransformation().template cast<double>();
    record.hessian = reg.getFinalHessian();
  }
  record.ms.registration += msSince(t);
  if (!T.allFinite() || !record.hessian.allFinite()) { // never a NaN pose
    T = start;
    record.hessian.setZero();
    record.converged = false;
  }
  const Eigen::Matrix4d& previous = records_.back().pose;
  if (to_map) {
    record.pose = T;
    record.relative = previous.inverse() * T;
  } else {
    record.relative = T;
    record.pose = previous * T;
    // Left perturbation of T_{i-1}_i -> of T_0_i: xi_0 = Ad(T_0_{i-1}) xi, so
    // H_0 = Ad^-T H Ad^-1.
    const core::Matrix6d ad_inv = core::adjointSE3(previous).inverse();
    record.hessian = ad_inv.transpose() * record.hessian * ad_inv;
  }
}

template <typename PointT, typename Scalar>
bool
Odometry<PointT, Scalar>::isKeyframe(const Eigen::Matrix4d& pose) const
{
  if (records_.empty())
    return true;
  const Eigen::Matrix4d delta = impl_->last_keyframe.inverse() * pose;
  const double moved = delta.topRightCorner<3, 1>().norm();
  const double turned_deg
      = core::radToDeg(core::rotationAngle(delta.topLeftCorner<3, 3>()));
  return moved >= options_.keyframe_distance
         || turned_deg >= options_.keyframe_angle_deg;
}

template <typename PointT, typename Scalar>
void
Odometry<PointT, Scalar>::updateLocalMap(const Frame& frame,
                                         const Eigen::Matrix4d& pose,
                                         StageTimes& ms)
{
  const auto t = Clock::now();
  LocalMap<PointT>& local_map = impl_->local_map;
  local_map.add(frame.cloud, frame.weights, pose);
  const typename Cloud::Ptr& map = local_map.cloud();
  if (impl_->pcl_gicp) {
    impl_->pcl_gicp->setInputTarget(coordinates<PointT>(map));
  } else {
    auto& reg = impl_->wgicp;
    reg.setInputTarget(map); // its covariances are computed at the next alignment
    if (local_map.weighted())
      reg.setTargetWeights(std::move(local_map.weights()));
    else
      reg.clearTargetWeights();
  }
  ms.map = msSince(t);
}

template <typename PointT, typename Scalar>
void
Odometry<PointT, Scalar>::keepAsTarget(const Frame& frame)
{
  if (impl_->pcl_gicp) {
    // After the first frame, the frame's coordinates were copied to register it: that
    // copy, the registration's source, becomes its target.
    auto& reg = *impl_->pcl_gicp;
    reg.setInputTarget(records_.empty() ? coordinates<PointT>(frame.cloud)
                                        : reg.getInputSource());
    return;
  }
  auto& reg = impl_->wgicp;
  if (records_.empty()) { // the first frame (or the first after reset) is only a target
    handOver(reg, frame, Side::Target);
    return;
  }
  // The frame just registered becomes the target with its kd-tree, covariances and
  // weights: nothing is computed twice.
  reg.swapSourceAndTarget();
}

template class Odometry<pcl::PointXYZ, double>;
template class Odometry<pcl::PointXYZI, float>;

} // namespace odometry
} // namespace pcl_wgicp
