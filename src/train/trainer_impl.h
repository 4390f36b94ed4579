// Private to the trainer's sources: its state and the helpers both files use.
#pragma once

#include <pcl_wgicp/train/trainer.h>
#include <pcl_wgicp/wgicp.h>

#include <memory>
#include <random>
#include <vector>

namespace pcl_wgicp
{
namespace train
{
namespace detail
{

using Registration
    = WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ, double>;

/** dst = src (parameters, standardisation), running on the given threads. */
inline void
copyNetwork(const core::WeightNetwork<float>& src,
            int threads,
            core::WeightNetwork<float>& dst)
{
  if (dst.getArchitecture() != src.getArchitecture())
    dst = core::WeightNetwork<float>(src.getArchitecture());
  dst.setParameters(src.getParameters());
  dst.setInputStandardization(src.getInputMean(), src.getInputStd());
  dst.setNumberOfThreads(threads);
}

/** Constant-velocity guess for (target t, source t + s): the motion of (t - s, t). */
inline Eigen::Matrix4d
constantVelocityGuess(const Sequence& sequence, const PairIndex& pair)
{
  const std::size_t step = pair.source - pair.target;
  if (pair.target < step)
    return Eigen::Matrix4d::Identity();
  return relativePose(sequence, pair.target - step, pair.target);
}

/** The rotation about z by angle (radians). */
Eigen::Matrix4d yawMatrix(double angle);

/** The scan rotated by yaw (trainer augmentation), with a fraction dropout of its
 * points dropped and Gaussian range noise of standard deviation noise (metres). */
Cloud::Ptr augmentCloud(const Cloud& cloud,
                        const Eigen::Matrix4d& yaw,
                        double dropout,
                        double noise,
                        std::mt19937& rng);

} // namespace detail

/** A validation frame's features, computed once (they do not depend on the network). */
struct Trainer::ValidationFrame {
  bool ok = false;
  CloudFeatures features;
};

struct Trainer::Impl {
  std::vector<std::shared_ptr<const Sequence>> training;
  std::vector<std::shared_ptr<const Sequence>> validation;
  std::vector<std::vector<ValidationFrame>>
      validation_frames; // per validation sequence
  detail::Registration registration;
  core::WeightNetwork<float> source_net;
  core::WeightNetwork<float> target_net;
  CloudFeatures source_features;
  CloudFeatures target_features;
  // The registration's own defaults, for validation runs.
  int default_max_iterations = registration.getMaximumIterations();
  double default_transformation_epsilon = registration.getTransformationEpsilon();
  double default_rotation_epsilon = registration.getRotationEpsilon();
};

} // namespace train
} // namespace pcl_wgicp
