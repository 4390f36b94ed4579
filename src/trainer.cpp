// The training loop of the weight network (train/trainer.h).
#include <pcl_wgicp/train/trainer.h>

#include <pcl_wgicp/core/point_features.h>
#include <pcl_wgicp/core/se3.h>
#include <pcl_wgicp/core/training_losses.h>
#include <pcl_wgicp/eval/odometry_metrics.h>
#include <pcl_wgicp/odometry/odometry.h>
#include <pcl_wgicp/wgicp.h>

#include <pcl/console/print.h>

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace pcl_wgicp
{
namespace train
{

namespace
{

using Registration = WeightedGeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ, double>;

Eigen::Matrix4d
yawMatrix(double angle)
{
  Eigen::Matrix4d R = Eigen::Matrix4d::Identity();
  R(0, 0) = std::cos(angle);
  R(0, 1) = -std::sin(angle);
  R(1, 0) = std::sin(angle);
  R(1, 1) = std::cos(angle);
  return R;
}

/** The scan rotated about z, with dropout and range noise. */
Cloud::Ptr
augmentCloud(const Cloud& cloud, const Eigen::Matrix4d& yaw, double dropout, double noise,
             std::mt19937& rng)
{
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  Cloud::Ptr out(new Cloud);
  out->reserve(cloud.size());
  const Eigen::Matrix3d R = yaw.topLeftCorner<3, 3>();
  for (const auto& p : cloud) {
    // Draw both numbers for every point so the stream does not depend on outcomes.
    const double u = uniform(rng);
    const double n = normal(rng);
    if (u < dropout)
      continue;
    Eigen::Vector3d q(p.x, p.y, p.z);
    const double range = q.norm();
    if (range > 1e-6)
      q *= 1.0 + noise * n / range;
    q = R * q;
    out->push_back(pcl::PointXYZ(static_cast<float>(q.x()), static_cast<float>(q.y()),
                                 static_cast<float>(q.z())));
  }
  out->width = static_cast<std::uint32_t>(out->size());
  out->height = 1;
  out->is_dense = true;
  return out;
}

int
resolveThreads(int threads)
{
  return threads > 0 ? threads : std::max(1, omp_get_max_threads());
}

} // namespace

namespace
{

/** The network on one cloud, through the rejection transform; also the transform's
 * forward state (for its backward pass). */
std::vector<float>
rejectionWeights(core::WeightNetwork<float>& network, const Eigen::MatrixXf& features,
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
  Registration registration;
  core::WeightNetwork<float> source_net;
  core::WeightNetwork<float> target_net;
  CloudFeatures source_features;
  CloudFeatures target_features;
  // The registration's own defaults, for validation runs.
  int default_max_iterations = registration.getMaximumIterations();
  double default_transformation_epsilon = registration.getTransformationEpsilon();
  double default_rotation_epsilon = registration.getRotationEpsilon();
};

Trainer::Trainer(const TrainerOptions& options) : impl_(new Impl), options_(options)
{
  if (options_.batch_size < 1 || options_.epochs < 0 || options_.k_neighbours < 3
      || options_.soft_correspondences < 1 || !(options_.learning_rate > 0.0)
      || !(options_.dropout >= 0.0 && options_.dropout < 1.0) || options_.frame_steps.empty())
    throw std::invalid_argument("TrainerOptions: batch_size >= 1, epochs >= 0, k_neighbours >= 3, "
                                "soft_correspondences >= 1, learning_rate > 0, dropout in [0, 1) "
                                "and at least one frame step are required");
  for (const int s : options_.frame_steps)
    if (s < 1)
      throw std::invalid_argument("TrainerOptions: frame steps must be >= 1");
  if (options_.rejection_ratios.empty())
    throw std::invalid_argument("TrainerOptions: at least one rejection ratio (0 = soft only)");
  for (const double r : options_.rejection_ratios)
    if (!(r >= 0.0 && r < 1.0))
      throw std::invalid_argument("TrainerOptions: rejection ratios must be in [0, 1)");
}

Trainer::~Trainer() = default;

void
Trainer::addTrainingSequence(std::shared_ptr<const Sequence> sequence)
{
  impl_->training.push_back(std::move(sequence));
}

void
Trainer::addValidationSequence(std::shared_ptr<const Sequence> sequence)
{
  impl_->validation.push_back(std::move(sequence));
}

namespace
{

/** dst = src (parameters, standardisation), running on the given threads. */
void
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

std::vector<PairIndex>
allPairs(const std::vector<std::shared_ptr<const Sequence>>& sequences,
         const std::vector<int>& steps)
{
  std::vector<PairIndex> pairs;
  for (std::size_t s = 0; s < sequences.size(); ++s)
    for (const int step : steps)
      for (std::size_t t = 0; t + static_cast<std::size_t>(step) < sequences[s]->clouds.size();
           ++t)
        pairs.push_back({ s, t, t + static_cast<std::size_t>(step) });
  return pairs;
}

/** Constant-velocity guess for (target t, source t + s): the motion of (t - s, t). */
Eigen::Matrix4d
constantVelocityGuess(const Sequence& sequence, const PairIndex& pair)
{
  const std::size_t step = pair.source - pair.target;
  if (pair.target < step)
    return Eigen::Matrix4d::Identity();
  return relativePose(sequence, pair.target - step, pair.target);
}

} // namespace

std::size_t
Trainer::numTrainingPairs() const
{
  return allPairs(impl_->training, options_.frame_steps).size();
}

void
Trainer::inputStatistics(Eigen::VectorXf& mean, Eigen::VectorXf& stddev) const
{
  const int dim = core::kNumGeometricFeatures;
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(dim);
  Eigen::VectorXd sum_sq = Eigen::VectorXd::Zero(dim);
  double count = 0.0;
  CloudFeatures features;
  std::string error;
  for (const auto& sequence : impl_->training)
    for (const auto& cloud : sequence->clouds) {
      if (!computeCloudFeatures(*cloud, options_.k_neighbours, 1e-3,
                                resolveThreads(options_.threads), features, error))
        continue;
      const Eigen::MatrixXd f = features.features.cast<double>();
      sum += f.rowwise().sum();
      sum_sq += f.array().square().matrix().rowwise().sum();
      count += static_cast<double>(f.cols());
    }
  if (count < 2.0)
    throw std::runtime_error("Trainer::inputStatistics: no training cloud with enough points");
  const Eigen::VectorXd m = sum / count;
  const Eigen::VectorXd var = (sum_sq / count - m.cwiseProduct(m)).cwiseMax(0.0);
  mean = m.cast<float>();
  stddev = var.cwiseSqrt().cwiseMax(1e-6).cast<float>();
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
  const int threads = resolveThreads(options_.threads);
  std::string error;
  if (!computeCloudFeatures(target, options_.k_neighbours, 1e-3, threads, m.target_features,
                            error)
      || !computeCloudFeatures(source, options_.k_neighbours, 1e-3, threads, m.source_features,
                               error))
    return result;

  core::SigmoidRejection target_rejection, source_rejection;
  std::vector<float> target_weights(target.size(), 1.0f), source_weights(source.size(), 1.0f);
  if (network) {
    for (core::WeightNetwork<float>* net : { &m.source_net, &m.target_net })
      copyNetwork(*network, threads, *net);
    target_weights = rejectionWeights(m.target_net, m.target_features.features, target_rejection);
    source_weights = rejectionWeights(m.source_net, m.source_features.features, source_rejection);
  }

  Registration& reg = m.registration;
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

  const Registration::WeightGradients g = reg.backpropagate(loss.gradient);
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
                                          resolveThreads(options_.threads),
                                          frames[i].features,
                                          error);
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
  const int threads = resolveThreads(options_.threads);
  // Each frame's weights, once: as deployed (network) or every point 1 (plain GICP).
  std::vector<std::shared_ptr<const std::vector<float>>> weights(frames.size());
  if (network)
    copyNetwork(*network, threads, impl_->target_net);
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
        guess = constantVelocityGuess(sequence, { s, t - 1, t });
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
    out.sequence_translation_error.push_back(sequence_ok ? sequence_error / sequence_ok : 0.0);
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

std::vector<EpochRecord>
Trainer::train(core::WeightNetwork<float>& network,
               const std::function<void(const EpochRecord&)>& on_epoch,
               const std::function<void(int, int, double)>& on_pair)
{
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto elapsed = [&start] {
    return std::chrono::duration<double>(Clock::now() - start).count();
  };
  const pcl::console::VERBOSITY_LEVEL level = pcl::console::getVerbosityLevel();
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS); // refusals are counted instead

  if (network.getArchitecture().input_dim != core::kNumGeometricFeatures) {
    pcl::console::setVerbosityLevel(level);
    throw std::invalid_argument("Trainer::train: the network must take the "
                                + std::to_string(core::kNumGeometricFeatures)
                                + " geometric features (core/point_features.h) as input");
  }
  std::mt19937 rng(options_.seed);
  std::vector<PairIndex> pairs = allPairs(impl_->training, options_.frame_steps);
  if (pairs.empty()) {
    pcl::console::setVerbosityLevel(level);
    throw std::runtime_error("Trainer::train: no training pairs (sequences too short?)");
  }
  core::AdamOptions adam_options;
  adam_options.learning_rate = options_.learning_rate;
  core::AdamOptimizer<float> adam(network.getParameters().size(), adam_options);

  std::vector<EpochRecord> history;
  EpochRecord initial;
  initial.validation = validate(&network);
  initial.best = true;
  initial.learning_rate = options_.learning_rate;
  initial.seconds = elapsed();
  history.push_back(initial);
  if (on_epoch)
    on_epoch(initial);
  double best = impl_->validation.empty() ? std::numeric_limits<double>::infinity()
                                          : initial.validation.loss;
  Eigen::VectorXf best_parameters = network.getParameters();
  int since_best = 0;

  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const int per_epoch = options_.pairs_per_epoch > 0 ? options_.pairs_per_epoch
                                                     : static_cast<int>(pairs.size());
  std::size_t cursor = pairs.size(); // reshuffle at the first draw
  for (int epoch = 1; epoch <= options_.epochs; ++epoch) {
    EpochRecord record;
    record.epoch = epoch;
    Eigen::VectorXf batch = Eigen::VectorXf::Zero(network.getParameters().size());
    int in_batch = 0;
    double loss_sum = 0.0;
    const auto step = [&] {
      if (in_batch == 0)
        return;
      batch /= static_cast<float>(in_batch);
      const float norm = batch.norm();
      if (options_.gradient_clip > 0.0 && norm > options_.gradient_clip)
        batch *= static_cast<float>(options_.gradient_clip) / norm;
      adam.step(network.parameters(), batch);
      batch.setZero();
      in_batch = 0;
    };
    for (int k = 0; k < per_epoch; ++k) {
      if (cursor >= pairs.size()) {
        std::shuffle(pairs.begin(), pairs.end(), rng);
        cursor = 0;
      }
      const PairIndex pair = pairs[cursor++];
      const Sequence& sequence = *impl_->training[pair.sequence];
      Eigen::Matrix4d T_gt = relativePose(sequence, pair.target, pair.source);
      Eigen::Matrix4d guess = uniform(rng) < options_.identity_guess_probability
                                  ? Eigen::Matrix4d::Identity()
                                  : constantVelocityGuess(sequence, pair);
      Cloud::ConstPtr target = sequence.clouds[pair.target];
      Cloud::ConstPtr source = sequence.clouds[pair.source];
      if (options_.augment) {
        const double yaw = (2.0 * uniform(rng) - 1.0) * options_.yaw_range_deg * M_PI / 180.0;
        const Eigen::Matrix4d R = yawMatrix(yaw);
        target = augmentCloud(*target, R, options_.dropout, options_.range_noise, rng);
        source = augmentCloud(*source, R, options_.dropout, options_.range_noise, rng);
        T_gt = R * T_gt * R.transpose();
        guess = R * guess * R.transpose();
      }
      const double ratio = options_.rejection_ratios[std::uniform_int_distribution<std::size_t>(
          0, options_.rejection_ratios.size() - 1)(rng)];
      Eigen::VectorXf gradient = Eigen::VectorXf::Zero(batch.size());
      const PairResult r = runPair(&network, *target, *source, T_gt, guess, &gradient, ratio);
      if (!r.converged)
        ++record.skipped_not_converged;
      else if (r.loss > options_.max_loss)
        ++record.skipped_failed;
      else if (!r.has_gradient)
        ++record.skipped_no_gradient;
      else {
        batch += gradient;
        ++in_batch;
        ++record.train_pairs;
        loss_sum += r.loss;
        if (in_batch == options_.batch_size)
          step();
      }
      if (on_pair)
        on_pair(k + 1, per_epoch, record.train_pairs ? loss_sum / record.train_pairs : 0.0);
      if (options_.max_minutes > 0.0 && elapsed() > 60.0 * options_.max_minutes)
        break;
    }
    step();
    record.train_loss = record.train_pairs ? loss_sum / record.train_pairs : 0.0;
    record.validation = validate(&network);
    record.seconds = elapsed();
    if (impl_->validation.empty() || record.validation.loss < best) {
      best = impl_->validation.empty() ? best : record.validation.loss;
      best_parameters = network.getParameters();
      record.best = true;
      since_best = 0;
    } else {
      ++since_best;
      if (options_.decay_patience > 0 && since_best % options_.decay_patience == 0) {
        core::AdamOptions halved = adam.getOptions();
        halved.learning_rate *= 0.5;
        adam.setOptions(halved);
      }
    }
    record.learning_rate = adam.getOptions().learning_rate;
    history.push_back(record);
    if (on_epoch)
      on_epoch(record);
    if (since_best >= options_.patience && !impl_->validation.empty())
      break;
    if (options_.max_minutes > 0.0 && elapsed() > 60.0 * options_.max_minutes)
      break;
  }
  network.setParameters(best_parameters);
  pcl::console::setVerbosityLevel(level);
  return history;
}

} // namespace train
} // namespace pcl_wgicp
