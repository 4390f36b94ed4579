// Validation of the weight network (train/trainer.h): held-out sequences run through
// the odometry pipeline with the deployed settings; each frame's features are computed
// once.
#include <pcl_wgicp/common/threads.h>
#include <pcl_wgicp/core/training_losses.h>
#include <pcl_wgicp/eval/odometry_metrics.h>
#include <pcl_wgicp/odometry/odometry.h>
#include <pcl_wgicp/train/trainer.h>

#include "trainer_impl.h"

namespace pcl_wgicp
{
namespace train
{

const std::vector<Trainer::ValidationFrame>&
Trainer::validationFrames(std::size_t s)
{
  Impl& m = *impl_;
  if (m.validation_frames.size() < m.validation.size())
    m.validation_frames.resize(m.validation.size());
  std::vector<ValidationFrame>& frames = m.validation_frames[s];
  const Sequence& sequence = *m.validation[s];
  if (frames.size() != sequence.clouds.size()) {
    frames.assign(sequence.clouds.size(), ValidationFrame());
    std::string error;
    for (std::size_t i = 0; i < frames.size(); ++i)
      frames[i].ok = computeCloudFeatures(*sequence.clouds[i],
                                          options_.k_neighbours,
                                          1e-3,
                                          common::resolveThreadCount(options_.threads),
                                          frames[i].features,
                                          error,
                                          options_.feature_neighbourhood);
  }
  return frames;
}

std::vector<std::vector<PairResult>>
Trainer::validateSequence(const core::WeightNetwork<float>* network,
                          std::size_t s,
                          const std::vector<double>& ratios)
{
  const Sequence& sequence = *impl_->validation[s];
  const std::vector<ValidationFrame>& frames = validationFrames(s);
  const int threads = common::resolveThreadCount(options_.threads);
  // Each frame's weights, once: as deployed (network) or every point 1 (plain GICP).
  std::vector<std::shared_ptr<const std::vector<float>>> weights(frames.size());
  if (network)
    detail::copyNetwork(*network, threads, impl_->target_net);
  for (std::size_t i = 0; i < frames.size(); ++i)
    if (frames[i].ok)
      weights[i] = std::make_shared<const std::vector<float>>(
          network ? deployedWeights(impl_->target_net, frames[i].features.features)
                  : std::vector<float>(sequence.clouds[i]->size(), 1.0f));
  // results[t][r]: pair (t, t + 1) at ratio r; unconverged unless registered.
  std::vector<std::vector<PairResult>> results(frames.size() > 0 ? frames.size() - 1
                                                                 : 0,
                                               std::vector<PairResult>(ratios.size()));
  odometry::OdometryOptions o;
  o.voxel_size = 0.0;
  o.min_points = 0;
  o.covariance_neighbours = options_.k_neighbours;
  o.soft_correspondences = options_.soft_correspondences;
  o.soft_scale = options_.soft_scale;
  o.max_correspondence_distance = options_.max_correspondence_distance;
  o.threads = threads;
  for (std::size_t r = 0; r < ratios.size(); ++r) {
    o.rejection_ratio = network ? ratios[r] : 0.0;
    odometry::Odometry<pcl::PointXYZ, double> odo(o);
    for (std::size_t t = 0; t < frames.size(); ++t) {
      if (!frames[t].ok) { // the pairs with this frame fail; start again after it
        odo.reset();
        continue;
      }
      odometry::PreparedFrame<pcl::PointXYZ> frame;
      frame.cloud = sequence.clouds[t];
      frame.covariances = frames[t].features.covariances;
      frame.weights = weights[t];
      Eigen::Matrix4d guess = Eigen::Matrix4d::Identity(); // pair (t - 1, t)
      if (t > 0)
        guess = detail::constantVelocityGuess(sequence, { s, t - 1, t });
      const bool first = odo.getRecords().empty();
      const odometry::FrameRecord& record = odo.addPreparedFrame(frame, guess);
      if (first || !record.converged)
        continue;
      PairResult& result = results[t - 1][r];
      const Eigen::Matrix4d T_gt = relativePose(sequence, t - 1, t);
      result.converged = true;
      result.loss = core::frobeniusPoseLoss(record.relative, T_gt).value;
      const PoseError e = computePoseError(T_gt, record.relative);
      result.translation_error = e.translation_m;
      result.rotation_error = e.rotation_deg;
    }
  }
  return results;
}

ValidationResult
Trainer::validate(const core::WeightNetwork<float>* network)
{
  ValidationResult out;
  double loss = 0.0, t_err = 0.0, r_err = 0.0;
  const std::vector<double> ratios
      = network ? options_.rejection_ratios : std::vector<double>{ 0.0 };
  for (std::size_t s = 0; s < impl_->validation.size(); ++s) {
    const std::vector<std::vector<PairResult>> results
        = validateSequence(network, s, ratios);
    double sequence_error = 0.0;
    int sequence_ok = 0;
    for (const std::vector<PairResult>& pair : results)
      for (const PairResult& r : pair) {
        ++out.pairs;
        if (!r.converged || r.loss > options_.max_loss) {
          ++out.failed;
          loss += options_.max_loss;
          continue;
        }
        loss += r.loss;
        t_err += r.translation_error;
        r_err += r.rotation_error;
        sequence_error += r.translation_error;
        ++sequence_ok;
      }
    out.sequence_translation_error.push_back(sequence_ok ? sequence_error / sequence_ok
                                                         : 0.0);
  }
  if (out.pairs > 0)
    out.loss = loss / out.pairs;
  const int ok = out.pairs - out.failed;
  if (ok > 0) {
    out.translation_error = t_err / ok;
    out.rotation_error = r_err / ok;
  }
  return out;
}

} // namespace train
} // namespace pcl_wgicp
