// Frame-to-frame odometry (odometry/odometry.h).

// GCC 12 at -O3 reports a false -Warray-bounds inside Eigen's SSE loads when PCL's own
// GICP (its SVD transformation estimation) is instantiated; it is not in this file's
// code.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <pcl_wgicp/common/voxel_downsample.h>
#include <pcl_wgicp/odometry/odometry.h>

#include <pcl_wgicp/point_weight_estimation.h>
#include <pcl_wgicp/wgicp.h>

#include <pcl/filters/voxel_grid.h>
#include <pcl/registration/gicp.h>

#include <chrono>
#include <cmath>
#include <utility>

namespace pcl_wgicp
{
namespace odometry
{

namespace
{

using Clock = std::chrono::steady_clock;

double
msSince(Clock::time_point start)
{
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/** A registration that tells how many iterations its last alignment took. */
template <typename Base> class CountingRegistration : public Base
{
public:
  int iterations() const
  {
    return this->nr_iterations_;
  }
};

void
checkOptions(const OdometryOptions& o)
{
  if (!(o.voxel_size >= 0.0) || o.covariance_neighbours < 3
      || o.soft_correspondences < 1 || !(o.soft_scale > 0.0)
      || !(o.max_correspondence_distance > 0.0)
      || !(o.rejection_ratio >= 0.0 && o.rejection_ratio < 1.0) || o.threads < 0)
    throw OdometryError(
        "OdometryOptions: voxel_size >= 0, covariance_neighbours >= 3, "
        "soft_correspondences >= 1, soft_scale > 0, "
        "max_correspondence_distance > 0, rejection_ratio in [0, 1) and "
        "threads >= 0 are required");
  if (o.method == RegistrationMethod::PCL_GICP && !o.model.empty())
    throw OdometryError(
        "OdometryOptions: pcl::GeneralizedIterativeClosestPoint takes no "
        "weights (model)");
}

} // namespace

template <typename PointT, typename Scalar> struct Odometry<PointT, Scalar>::Impl {
  CountingRegistration<WeightedGeneralizedIterativeClosestPoint<PointT, PointT, Scalar>>
      wgicp;
  std::unique_ptr<
      CountingRegistration<pcl::GeneralizedIterativeClosestPoint<PointT, PointT>>>
      pcl_gicp;
  std::unique_ptr<PointWeightEstimation<PointT>> estimator;
  /** The previous frame: the next alignment's target. */
  Frame target;
  Eigen::Matrix4d velocity = Eigen::Matrix4d::Identity();
};

template <typename PointT, typename Scalar>
Odometry<PointT, Scalar>::Odometry(const OdometryOptions& options)
    : impl_(new Impl), options_(options)
{
  checkOptions(options_);
  auto& reg = impl_->wgicp;
  reg.setNumberOfThreads(static_cast<unsigned int>(options_.threads));
  reg.setCorrespondenceRandomness(options_.covariance_neighbours);
  reg.setSoftCorrespondences(options_.soft_correspondences);
  reg.setSoftCorrespondenceScale(options_.soft_scale);
  reg.setMaxCorrespondenceDistance(options_.max_correspondence_distance);
  reg.setRejectionRatio(options_.rejection_ratio);
  if (options_.method == RegistrationMethod::PCL_GICP) {
    impl_->pcl_gicp.reset(new CountingRegistration<
                          pcl::GeneralizedIterativeClosestPoint<PointT, PointT>>);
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
  impl_->target = Frame();
  impl_->velocity.setIdentity();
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
const FrameRecord&
Odometry<PointT, Scalar>::addFrame(const typename Cloud::ConstPtr& scan)
{
  StageTimes ms;
  const Frame frame = prepare(scan, ms);
  return track(frame, impl_->velocity, ms);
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
Odometry<PointT, Scalar>::prepare(const typename Cloud::ConstPtr& scan, StageTimes& ms)
{
  if (!scan)
    throw OdometryError("frame " + std::to_string(records_.size()) + ": no cloud");
  Frame frame;
  // Stage 1, deskewing with impl_->velocity, goes here.
  // Stage 2: downsample.
  auto t = Clock::now();
  if (options_.voxel_size > 0.0) {
    frame.cloud = common::voxelDownsample<PointT>(scan, options_.voxel_size);
  } else
    frame.cloud = scan;
  ms.downsample = msSince(t);
  if (frame.cloud->size() < options_.min_points)
    throw OdometryError("only " + std::to_string(frame.cloud->size())
                        + " points after voxel downsampling");
  // Stage 3: covariances and weights.
  if (impl_->estimator) {
    t = Clock::now();
    pcl::PointCloud<PointWeight> weights;
    impl_->estimator->setInputCloud(frame.cloud);
    impl_->estimator->compute(weights);
    if (weights.size() != frame.cloud->size())
      throw OdometryError("frame " + std::to_string(records_.size())
                          + ": the weight estimation failed");
    auto values = std::make_shared<std::vector<float>>(weights.size());
    for (std::size_t i = 0; i < weights.size(); ++i)
      (*values)[i] = weights[i].weight;
    frame.weights = std::move(values);
    frame.covariances = impl_->estimator->getCovariances();
    ms.network = msSince(t);
  }
  return frame;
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
  if (!records_.empty()) {
    // Stage 4: the guess. Stage 5: register to the previous frame (scan-to-map would
    // register to a local map here instead).
    record.guess = guess;
    const auto t = Clock::now();
    Cloud aligned;
    Eigen::Matrix4d T;
    if (impl_->pcl_gicp) {
      auto& reg = *impl_->pcl_gicp;
      reg.setInputSource(frame.cloud);
      reg.setInputTarget(impl_->target.cloud);
      reg.align(aligned, guess.cast<float>());
      record.converged = reg.hasConverged();
      record.iterations = reg.iterations();
      T = reg.getFinalTransformation().template cast<double>();
    } else {
      auto& reg = impl_->wgicp;
      reg.setInputSource(frame.cloud);
      if (frame.covariances)
        reg.setSourceCovariances(frame.covariances);
      if (frame.weights)
        reg.setSourceWeights(*frame.weights);
      // The target (previous frame, its tree, covariances and weights) is already in
      // place.
      reg.align(aligned, guess.template cast<Scalar>());
      record.converged = reg.hasConverged();
      record.iterations = reg.iterations();
      T = reg.getFinalTransformation().template cast<double>();
    }
    record.ms.registration = msSince(t);
    if (!T.allFinite()) { // never a NaN pose: keep the guess
      T = guess;
      record.converged = false;
    }
    record.relative = T;
    record.pose = records_.back().pose * T;
    impl_->velocity = T; // the constant-velocity guess of the next frame
  }
  // Stage 6.
  keepAsTarget(frame);
  records_.push_back(record);
  return records_.back();
}

template <typename PointT, typename Scalar>
void
Odometry<PointT, Scalar>::keepAsTarget(const Frame& frame)
{
  impl_->target = frame;
  if (impl_->pcl_gicp)
    return;
  auto& reg = impl_->wgicp;
  if (records_.empty()) { // the first frame (or the first after reset) is only a target
    reg.setInputTarget(frame.cloud);
    if (frame.covariances)
      reg.setTargetCovariances(frame.covariances);
    if (frame.weights)
      reg.setTargetWeights(*frame.weights);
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
