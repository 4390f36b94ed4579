// One training pair: features, weights, registration, and the gradient of the pose loss
// with respect to the network's parameters (train/trainer.h).
#include <pcl_wgicp/train/trainer.h>

#include <pcl_wgicp/common/threads.h>
#include <pcl_wgicp/core/training_losses.h>
#include <pcl_wgicp/eval/odometry_metrics.h>

#include "trainer_impl.h"

#include <utility>

namespace pcl_wgicp
{
namespace train
{

namespace
{

/** The network on one cloud, through the rejection transform; also the transform's
 * forward state (for its backward pass). */
std::vector<float>
rejectionWeights(core::WeightNetwork<float>& network,
                 const Eigen::MatrixXf& features,
                 core::SigmoidRejection& rejection)
{
  Eigen::VectorXf w;
  network.forward(features, w);
  rejection = core::sigmoidRejection(w.cast<double>());
  std::vector<float> out(static_cast<std::size_t>(w.size()));
  for (Eigen::Index i = 0; i < w.size(); ++i)
    out[static_cast<std::size_t>(i)] = static_cast<float>(rejection.weights(i));
  return out;
}

} // namespace

std::vector<float>
deployedWeights(core::WeightNetwork<float>& network, const Eigen::MatrixXf& features)
{
  core::SigmoidRejection rejection;
  return rejectionWeights(network, features, rejection);
}

PairResult
Trainer::runPair(const core::WeightNetwork<float>* network,
                 const Cloud& target,
                 const Cloud& source,
                 const Eigen::Matrix4d& T_gt,
                 const Eigen::Matrix4d& guess,
                 Eigen::VectorXf* gradient,
                 double rejection_ratio)
{
  PairResult result;
  Impl& m = *impl_;
  const int threads = common::resolveThreadCount(options_.threads);
  std::string error;
  if (!computeCloudFeatures(target,
                            options_.k_neighbours,
                            1e-3,
                            threads,
                            m.target_features,
                            error,
                            options_.feature_neighbourhood)
      || !computeCloudFeatures(source,
                               options_.k_neighbours,
                               1e-3,
                               threads,
                               m.source_features,
                               error,
                               options_.feature_neighbourhood))
    return result;

  core::SigmoidRejection target_rejection, source_rejection;
  std::vector<float> target_weights(target.size(), 1.0f),
      source_weights(source.size(), 1.0f);
  if (network) {
    for (core::WeightNetwork<float>* net : { &m.source_net, &m.target_net })
      detail::copyNetwork(*network, threads, *net);
    target_weights
        = rejectionWeights(m.target_net, m.target_features.features, target_rejection);
    source_weights
        = rejectionWeights(m.source_net, m.source_features.features, source_rejection);
  }

  detail::Registration& reg = m.registration;
  reg.setNumberOfThreads(static_cast<unsigned int>(threads));
  reg.setInputTarget(target.makeShared());
  reg.setInputSource(source.makeShared());
  reg.setTargetCovariances(m.target_features.covariances);
  reg.setSourceCovariances(m.source_features.covariances);
  reg.setTargetWeights(std::move(target_weights));
  reg.setSourceWeights(std::move(source_weights));
  reg.setCorrespondenceRandomness(options_.k_neighbours);
  reg.setSoftCorrespondences(options_.soft_correspondences);
  reg.setSoftCorrespondenceScale(options_.soft_scale);
  reg.setMaxCorrespondenceDistance(options_.max_correspondence_distance);
  reg.setRejectionRatio(network ? rejection_ratio : 0.0);
  if (gradient) { // the implicit gradient needs a tight optimum
    reg.setMaximumIterations(options_.max_iterations);
    reg.setTransformationEpsilon(options_.epsilon);
    reg.setRotationEpsilon(options_.epsilon);
  } else { // as deployed: the registration's defaults
    reg.setMaximumIterations(m.default_max_iterations);
    reg.setTransformationEpsilon(m.default_transformation_epsilon);
    reg.setRotationEpsilon(m.default_rotation_epsilon);
  }
  Cloud aligned;
  reg.align(aligned, guess);
  result.converged = reg.hasConverged();
  if (!result.converged)
    return result;
  const Eigen::Matrix4d T = reg.getFinalTransformation();
  const core::PoseLoss loss = core::frobeniusPoseLoss(T, T_gt);
  result.loss = loss.value;
  const PoseError error_of_pose = computePoseError(T_gt, T);
  result.translation_error = error_of_pose.translation_m;
  result.rotation_error = error_of_pose.rotation_deg;
  if (!gradient || !network || result.loss > options_.max_loss)
    return result;

  const detail::Registration::WeightGradients g = reg.backpropagate(loss.gradient);
  if (!g.valid || !g.source.allFinite() || !g.target.allFinite())
    return result;
  Eigen::VectorXf dparams;
  const Eigen::VectorXf d_target
      = core::sigmoidRejectionBackward(target_rejection, g.target).cast<float>();
  m.target_net.backward(d_target, dparams);
  *gradient += dparams;
  const Eigen::VectorXf d_source
      = core::sigmoidRejectionBackward(source_rejection, g.source).cast<float>();
  m.source_net.backward(d_source, dparams);
  *gradient += dparams;
  result.has_gradient = gradient->allFinite();
  return result;
}

} // namespace train
} // namespace pcl_wgicp
