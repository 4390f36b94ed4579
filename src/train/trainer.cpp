// The training loop of the weight network (train/trainer.h); one pair's registration
// and gradient are in trainer_pair.cpp, validation in trainer_validation.cpp.
#include <pcl_wgicp/train/trainer.h>

#include <pcl_wgicp/common/console_level.h>
#include <pcl_wgicp/common/threads.h>
#include <pcl_wgicp/core/angles.h>
#include <pcl_wgicp/core/model_io.h>
#include <pcl_wgicp/core/point_features.h>
#include <pcl_wgicp/core/se3.h>
#include <pcl_wgicp/core/training_losses.h>
#include <pcl_wgicp/eval/odometry_metrics.h>
#include <pcl_wgicp/odometry/odometry.h>
#include <pcl_wgicp/train/checkpoint.h>
#include <pcl_wgicp/wgicp.h>

#include "trainer_impl.h"

#include <pcl/console/print.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <tuple>

namespace pcl_wgicp
{
namespace train
{

Trainer::Trainer(const TrainerOptions& options) : impl_(new Impl), options_(options)
{
  if (options_.batch_size < 1 || options_.epochs < 0 || options_.k_neighbours < 3
      || options_.soft_correspondences < 1 || !(options_.learning_rate > 0.0)
      || !(options_.dropout >= 0.0 && options_.dropout < 1.0)
      || options_.frame_steps.empty())
    throw std::invalid_argument(
        "TrainerOptions: batch_size >= 1, epochs >= 0, k_neighbours >= 3, "
        "soft_correspondences >= 1, learning_rate > 0, dropout in [0, 1) "
        "and at least one frame step are required");
  for (const int s : options_.frame_steps)
    if (s < 1)
      throw std::invalid_argument("TrainerOptions: frame steps must be >= 1");
  if (options_.resume && options_.checkpoint_path.empty())
    throw std::invalid_argument("TrainerOptions: resume needs a checkpoint_path");
  if (options_.rejection_ratios.empty())
    throw std::invalid_argument(
        "TrainerOptions: at least one rejection ratio (0 = soft only)");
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

std::vector<PairIndex>
allPairs(const std::vector<std::shared_ptr<const Sequence>>& sequences,
         const std::vector<int>& steps)
{
  std::vector<PairIndex> pairs;
  for (std::size_t s = 0; s < sequences.size(); ++s)
    for (const int step : steps)
      for (std::size_t t = 0;
           t + static_cast<std::size_t>(step) < sequences[s]->clouds.size();
           ++t)
        pairs.push_back({ s, t, t + static_cast<std::size_t>(step) });
  return pairs;
}

/** Everything that decides a run's result (threads, epochs, max_minutes and the
 * checkpoint settings aside), hashed: a checkpoint is resumed only by its own run. */
std::uint64_t
runFingerprint(const TrainerOptions& o,
               const std::vector<PairIndex>& pairs,
               std::size_t validation_sequences,
               const core::WeightNetwork<float>& network)
{
  std::ostringstream s;
  s << std::hexfloat << o.seed << ' ' << o.pairs_per_epoch << ' ' << o.batch_size << ' '
    << o.learning_rate << ' ' << o.gradient_clip << ' ' << o.patience << ' '
    << o.decay_patience << ' ' << o.k_neighbours << ' '
    << static_cast<int>(o.feature_neighbourhood) << ' ' << o.soft_correspondences << ' '
    << o.soft_scale << ' ' << o.max_correspondence_distance << ' ' << o.max_iterations
    << ' ' << o.epsilon << ' ' << o.max_loss << ' ' << o.augment << ' '
    << o.yaw_range_deg << ' ' << o.dropout << ' ' << o.range_noise << ' '
    << o.identity_guess_probability << " |";
  for (const int step : o.frame_steps)
    s << ' ' << step;
  s << " |";
  for (const double r : o.rejection_ratios)
    s << ' ' << r;
  s << " | " << validation_sequences << " |";
  for (const PairIndex& p : pairs)
    s << ' ' << p.sequence << ':' << p.target << ':' << p.source;
  const core::NetworkArchitecture& arch = network.getArchitecture();
  s << " | " << arch.input_dim;
  for (const auto* v :
       { &network.getParameters(), &network.getInputMean(), &network.getInputStd() })
    for (Eigen::Index i = 0; i < v->size(); ++i)
      s << ' ' << (*v)(i);
  const std::string text = s.str();
  return core::fnv1a64(reinterpret_cast<const std::uint8_t*>(text.data()), text.size());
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
      if (!computeCloudFeatures(*cloud,
                                options_.k_neighbours,
                                1e-3,
                                common::resolveThreadCount(options_.threads),
                                features,
                                error,
                                options_.feature_neighbourhood))
        continue;
      const Eigen::MatrixXd f = features.features.cast<double>();
      sum += f.rowwise().sum();
      sum_sq += f.array().square().matrix().rowwise().sum();
      count += static_cast<double>(f.cols());
    }
  if (count < 2.0)
    throw std::runtime_error(
        "Trainer::inputStatistics: no training cloud with enough points");
  const Eigen::VectorXd m = sum / count;
  const Eigen::VectorXd var = (sum_sq / count - m.cwiseProduct(m)).cwiseMax(0.0);
  mean = m.cast<float>();
  stddev = var.cwiseSqrt().cwiseMax(1e-6).cast<float>();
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
  // Registration refusals are counted instead of printed, until train() returns or
  // throws.
  const common::ScopedConsoleLevel quiet(pcl::console::L_ALWAYS);

  if (network.getArchitecture().input_dim != core::kNumGeometricFeatures) {
    throw std::invalid_argument(
        "Trainer::train: the network must take the "
        + std::to_string(core::kNumGeometricFeatures)
        + " geometric features (core/point_features.h) as input");
  }
  std::mt19937 rng(options_.seed);
  std::vector<PairIndex> pairs = allPairs(impl_->training, options_.frame_steps);
  if (pairs.empty()) {
    throw std::runtime_error(
        "Trainer::train: no training pairs (sequences too short?)");
  }
  const std::uint64_t fingerprint
      = runFingerprint(options_, pairs, impl_->validation.size(), network);
  core::AdamOptions adam_options;
  adam_options.learning_rate = options_.learning_rate;
  core::AdamOptimizer<float> adam(network.getParameters().size(), adam_options);

  std::vector<EpochRecord> history;
  double best
      = impl_->validation.empty() ? std::numeric_limits<double>::infinity() : 0.0;
  Eigen::VectorXf best_parameters = network.getParameters();
  int since_best = 0;
  std::size_t cursor = pairs.size(); // reshuffle at the first draw
  double seconds_before = 0.0;       // of the run before a resume
  const auto saveState = [&](bool finished) {
    if (options_.checkpoint_path.empty())
      return;
    TrainingCheckpoint c;
    c.fingerprint = fingerprint;
    c.finished = finished;
    c.since_best = since_best;
    c.best_loss = best;
    c.history = history;
    c.parameters = network.getParameters();
    c.best_parameters = best_parameters;
    c.adam_first_moment = adam.getFirstMoment();
    c.adam_second_moment = adam.getSecondMoment();
    c.adam_steps = adam.getStepCount();
    c.learning_rate = adam.getOptions().learning_rate;
    std::ostringstream rng_state;
    rng_state << rng;
    c.rng_state = rng_state.str();
    c.pairs = pairs;
    c.cursor = cursor;
    saveCheckpoint(c, options_.checkpoint_path);
  };

  const bool resuming
      = options_.resume && std::filesystem::exists(options_.checkpoint_path);
  if (resuming) {
    const std::string& path = options_.checkpoint_path;
    TrainingCheckpoint c = loadCheckpoint(path);
    std::vector<PairIndex> sorted = c.pairs, expected = pairs;
    const auto order = [](const PairIndex& a, const PairIndex& b) {
      return std::tie(a.sequence, a.target, a.source)
             < std::tie(b.sequence, b.target, b.source);
    };
    std::sort(sorted.begin(), sorted.end(), order);
    std::sort(expected.begin(), expected.end(), order);
    const auto same = [](const PairIndex& a, const PairIndex& b) {
      return a.sequence == b.sequence && a.target == b.target && a.source == b.source;
    };
    if (c.fingerprint != fingerprint
        || c.parameters.size() != network.getParameters().size()
        || !std::equal(
            sorted.begin(), sorted.end(), expected.begin(), expected.end(), same))
      throw CheckpointError(path
                            + ": the checkpoint belongs to another training run (other "
                              "options, data or initial network)");
    std::istringstream rng_state(c.rng_state);
    rng_state >> rng;
    if (!rng_state)
      throw CheckpointError(path
                            + ": not a valid training checkpoint: the random "
                              "generator's state");
    network.setParameters(c.parameters);
    adam.setState(c.adam_first_moment, c.adam_second_moment, c.adam_steps);
    core::AdamOptions restored = adam.getOptions();
    restored.learning_rate = c.learning_rate;
    adam.setOptions(restored);
    best = c.best_loss;
    best_parameters = c.best_parameters;
    since_best = c.since_best;
    pairs = std::move(c.pairs);
    cursor = static_cast<std::size_t>(c.cursor);
    history = std::move(c.history);
    seconds_before = history.back().seconds;
    for (EpochRecord& r : history) {
      r.restored = true;
      if (on_epoch)
        on_epoch(r);
    }
    if (c.finished) {
      network.setParameters(best_parameters);
      return history;
    }
  } else {
    EpochRecord initial;
    initial.validation = validate(&network);
    initial.best = true;
    initial.learning_rate = options_.learning_rate;
    initial.seconds = elapsed();
    history.push_back(initial);
    if (!impl_->validation.empty())
      best = initial.validation.loss;
    saveState(false);
    if (on_epoch)
      on_epoch(initial);
  }

  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  const int per_epoch = options_.pairs_per_epoch > 0 ? options_.pairs_per_epoch
                                                     : static_cast<int>(pairs.size());
  for (int epoch = history.back().epoch + 1; epoch <= options_.epochs; ++epoch) {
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
                                  : detail::constantVelocityGuess(sequence, pair);
      Cloud::ConstPtr target = sequence.clouds[pair.target];
      Cloud::ConstPtr source = sequence.clouds[pair.source];
      if (options_.augment) {
        const double yaw
            = (2.0 * uniform(rng) - 1.0) * core::degToRad(options_.yaw_range_deg);
        const Eigen::Matrix4d R = detail::yawMatrix(yaw);
        target = detail::augmentCloud(
            *target, R, options_.dropout, options_.range_noise, rng);
        source = detail::augmentCloud(
            *source, R, options_.dropout, options_.range_noise, rng);
        T_gt = R * T_gt * R.transpose();
        guess = R * guess * R.transpose();
      }
      const double ratio
          = options_.rejection_ratios[std::uniform_int_distribution<std::size_t>(
              0, options_.rejection_ratios.size() - 1)(rng)];
      Eigen::VectorXf gradient = Eigen::VectorXf::Zero(batch.size());
      const PairResult r
          = runPair(&network, *target, *source, T_gt, guess, &gradient, ratio);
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
        on_pair(
            k + 1, per_epoch, record.train_pairs ? loss_sum / record.train_pairs : 0.0);
      if (options_.max_minutes > 0.0 && elapsed() > 60.0 * options_.max_minutes)
        break;
    }
    step();
    record.train_loss = record.train_pairs ? loss_sum / record.train_pairs : 0.0;
    record.validation = validate(&network);
    record.seconds = seconds_before + elapsed();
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
    const bool stop_early
        = since_best >= options_.patience && !impl_->validation.empty();
    saveState(stop_early);
    if (on_epoch)
      on_epoch(record);
    if (stop_early)
      break;
    if (options_.max_minutes > 0.0 && elapsed() > 60.0 * options_.max_minutes)
      break;
  }
  network.setParameters(best_parameters);
  return history;
}

} // namespace train
} // namespace pcl_wgicp
