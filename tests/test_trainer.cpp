// train::Trainer and train/dataset.h: features equal the estimator's, a tiny seeded
// training run lowers the loss and is reproducible, and the shipped default model
// validates and runs.
#include <pcl_wgicp/core/model_io.h>
#include <pcl_wgicp/core/point_features.h>
#include <pcl_wgicp/eval/odometry_metrics.h>
#include <pcl_wgicp/model_path.h>
#include <pcl_wgicp/point_weight_estimation.h>
#include <pcl_wgicp/train/checkpoint.h>
#include <pcl_wgicp/train/dataset.h>
#include <pcl_wgicp/train/trainer.h>

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

// This file's own namespace: the unity build compiles several test files together.
namespace test_trainer
{

using namespace pcl_wgicp;

namespace
{

/** A small simulated drive: coarse azimuth, coarse voxels, a handful of frames. */
std::shared_ptr<const train::Sequence>
tinyDrive(std::uint64_t seed, std::size_t frames)
{
  LidarSimulatorParameters p;
  p.lidar.azimuth_step_deg = 1.0;
  p.lidar.max_range = 60.0;
  p.seed = seed;
  return std::make_shared<train::Sequence>(train::simulateSequence(
      LidarSimulator::builtinPath(frames), p, 0.6, "tiny " + std::to_string(seed)));
}

train::TrainerOptions
tinyOptions()
{
  train::TrainerOptions o;
  o.seed = 3;
  o.epochs = 4;
  o.pairs_per_epoch = 0;
  o.batch_size = 2;
  o.learning_rate = 3e-3;
  o.frame_steps = { 1 };
  o.augment = false;
  o.identity_guess_probability = 0.0;
  o.patience = 10;
  o.threads = 2;
  return o;
}

core::WeightNetwork<float>
initialNetwork(train::Trainer& trainer)
{
  core::WeightNetwork<float> net;
  net.initialize(5);
  Eigen::VectorXf mean, stddev;
  trainer.inputStatistics(mean, stddev);
  net.setInputStandardization(mean, stddev);
  return net;
}

/** Mean pose loss of the sequence's consecutive pairs from the ground-truth guess
 * perturbed by a fixed offset. */
double
meanLoss(train::Trainer& trainer,
         const core::WeightNetwork<float>* net,
         const train::Sequence& seq)
{
  double sum = 0.0;
  int n = 0;
  for (std::size_t t = 0; t + 1 < seq.clouds.size(); ++t) {
    const Eigen::Matrix4d gt = train::relativePose(seq, t, t + 1);
    Eigen::Matrix4d guess = gt;
    guess(0, 3) += 0.3;
    const train::PairResult r
        = trainer.runPair(net, *seq.clouds[t], *seq.clouds[t + 1], gt, guess, nullptr);
    EXPECT_TRUE(r.converged) << t;
    sum += r.loss;
    ++n;
  }
  return sum / n;
}

} // namespace

TEST(TrainerData, FeaturesAreTheEstimatorsBitForBit)
{
  const auto seq = tinyDrive(9, 1);
  const train::Cloud::Ptr& cloud = seq->clouds[0];
  ASSERT_GT(cloud->size(), 500u);
  train::CloudFeatures f;
  std::string error;
  ASSERT_TRUE(train::computeCloudFeatures(*cloud, 20, 1e-3, 2, f, error)) << error;

  core::WeightNetwork<float> net;
  net.initialize(1);
  PointWeightEstimation<pcl::PointXYZ> est;
  est.setModel(core::makeModel(net, core::pointFeatureNames(false)));
  est.setInputCloud(cloud);
  est.setNumberOfThreads(1);
  pcl::PointCloud<PointWeight> w;
  est.compute(w);
  ASSERT_EQ(est.getFeatures().cols(), f.features.cols());
  EXPECT_TRUE(est.getFeatures() == f.features);
  ASSERT_EQ(est.getCovariances()->size(), f.covariances->size());
  for (std::size_t i = 0; i < cloud->size(); ++i)
    ASSERT_TRUE((*est.getCovariances())[i] == (*f.covariances)[i]) << i;

  // deployedWeights is what the estimator outputs.
  const std::vector<float> deployed = train::deployedWeights(net, f.features);
  for (std::size_t i = 0; i < cloud->size(); ++i)
    ASSERT_EQ(deployed[i], w[i].weight) << i;

  // Too few points: a clear refusal.
  train::Cloud small;
  small.push_back(pcl::PointXYZ(0, 0, 0));
  EXPECT_FALSE(train::computeCloudFeatures(small, 20, 1e-3, 1, f, error));
  EXPECT_NE(error.find("fewer than k"), std::string::npos) << error;
}

TEST(TrainerData, BadSequencesAreClearErrors)
{
  const auto dir = std::filesystem::temp_directory_path()
                   / ("pcl_wgicp_trainer_seq_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  pcl::PointCloud<pcl::PointXYZI> scan;
  for (int i = 0; i < 50; ++i) {
    pcl::PointXYZI p;
    p.x = 0.1f * i;
    p.y = 1.0f;
    p.z = 0.0f;
    p.intensity = 0.5f;
    scan.push_back(p);
  }
  saveKittiBin((dir / "000000.bin").string(), scan);
  saveKittiBin((dir / "000001.bin").string(), scan);
  PoseVector three(3, Eigen::Matrix4d::Identity());
  saveKittiPoses((dir / "poses.txt").string(), three);
  try {
    train::loadRealSequence(dir.string(), (dir / "poses.txt").string(), 0, 2, 0.5);
    ADD_FAILURE() << "a pose file of the wrong length must be refused";
  } catch (const SequenceError& e) {
    EXPECT_NE(std::string(e.what()).find("3 poses for 2 frames"), std::string::npos)
        << e.what();
  }
  saveKittiPoses((dir / "poses.txt").string(),
                 PoseVector(2, Eigen::Matrix4d::Identity()));
  EXPECT_THROW(
      train::loadRealSequence(dir.string(), (dir / "poses.txt").string(), 2, 5, 0.5),
      SequenceError);
  const train::Sequence ok
      = train::loadRealSequence(dir.string(), (dir / "poses.txt").string(), 1, 99, 0.0);
  EXPECT_EQ(ok.clouds.size(), 1u) << "the range is clamped to the sequence";
  EXPECT_EQ(ok.clouds[0]->size(), 50u);
  EXPECT_THROW(train::simulatorPath((dir / "poses.txt").string(), 0, 10),
               SequenceError);
  EXPECT_THROW(train::simulatorPath((dir / "missing.txt").string(), 0, 1),
               SequenceError);
  EXPECT_EQ(train::simulatorPath("", 3, 5).size(), 5u);
  std::filesystem::remove_all(dir);
}

TEST(TrainerData, DataDirectoryDefaultAndCheck)
{
  const char* before = std::getenv("PCL_WGICP_DATA_DIR");
  const std::string saved = before ? before : "";
  ::setenv("PCL_WGICP_DATA_DIR", "/some/where", 1);
  EXPECT_EQ(train::defaultDataDirectory(), "/some/where");
  ::setenv("PCL_WGICP_DATA_DIR", "", 1);
  EXPECT_EQ(train::defaultDataDirectory(), "../shared/data");
  if (before)
    ::setenv("PCL_WGICP_DATA_DIR", saved.c_str(), 1);
  else
    ::unsetenv("PCL_WGICP_DATA_DIR");
  EXPECT_FALSE(train::isDataDirectory(""));
  EXPECT_FALSE(train::isDataDirectory("/no/such/folder"));
  const auto dir = std::filesystem::temp_directory_path()
                   / ("pcl_wgicp_trainer_data_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  EXPECT_FALSE(train::isDataDirectory(dir.string()));
  std::ofstream(dir / "README.md") << "data\n";
  EXPECT_TRUE(train::isDataDirectory(dir.string()));
  std::filesystem::remove_all(dir);
}

TEST(TrainerData, RelativePoseAndPoseError)
{
  train::Sequence seq;
  Eigen::Matrix4d a = Eigen::Matrix4d::Identity(), b = Eigen::Matrix4d::Identity();
  b(0, 3) = 2.0;
  seq.poses = { a, b };
  const Eigen::Matrix4d rel = train::relativePose(seq, 0, 1);
  EXPECT_DOUBLE_EQ(rel(0, 3), 2.0);
  Eigen::Matrix4d est = rel;
  est(1, 3) += 0.03;
  const PoseError e = computePoseError(rel, est);
  EXPECT_NEAR(e.translation_m, 0.03, 1e-12);
  EXPECT_NEAR(e.rotation_deg, 0.0, 1e-9);
}

TEST(Trainer, RejectsBadOptions)
{
  train::TrainerOptions o;
  o.batch_size = 0;
  EXPECT_THROW(train::Trainer{ o }, std::invalid_argument);
  o = train::TrainerOptions();
  o.frame_steps = { 0 };
  EXPECT_THROW(train::Trainer{ o }, std::invalid_argument);
  train::Trainer empty{ train::TrainerOptions() };
  core::WeightNetwork<float> net;
  EXPECT_THROW(empty.train(net), std::runtime_error);
  core::NetworkArchitecture with_intensity;
  with_intensity.input_dim = 11;
  core::WeightNetwork<float> wide(with_intensity);
  EXPECT_THROW(empty.train(wide), std::invalid_argument);
}

// The check: a seeded run on tiny simulated data lowers the training loss
// measurably within a few epochs, and the model it produces loads and runs.
TEST(Trainer, TinySeededRunLowersTheLossAndIsReproducible)
{
  const auto seq = tinyDrive(17, 8);
  train::Trainer trainer(tinyOptions());
  trainer.addTrainingSequence(seq);
  trainer.addValidationSequence(seq); // keep the best epoch on these very pairs
  ASSERT_EQ(trainer.numTrainingPairs(), 7u);
  core::WeightNetwork<float> net = initialNetwork(trainer);
  const double before = meanLoss(trainer, &net, *seq);
  const auto history = trainer.train(net);
  ASSERT_GE(history.size(), 2u);
  EXPECT_EQ(history[0].epoch, 0);
  int used = 0;
  for (std::size_t e = 1; e < history.size(); ++e)
    used += history[e].train_pairs;
  EXPECT_GT(used, 14) << "most pairs should give a gradient";
  const double after = meanLoss(trainer, &net, *seq);
  std::printf("tiny run: mean pair loss %.5f before, %.5f after %zu epochs\n",
              before,
              after,
              history.size() - 1);
  EXPECT_LT(after, 0.9 * before) << "before " << before << " after " << after;
  double best_val = history[0].validation.loss;
  for (const auto& r : history)
    best_val = std::min(best_val, r.validation.loss);
  EXPECT_LT(best_val, history[0].validation.loss);

  // Same seed, other thread count: the same parameters.
  train::TrainerOptions o = tinyOptions();
  o.threads = 1;
  train::Trainer again(o);
  again.addTrainingSequence(seq);
  again.addValidationSequence(seq);
  core::WeightNetwork<float> net2 = initialNetwork(again);
  again.train(net2);
  EXPECT_TRUE(net2.getParameters() == net.getParameters());

  // The model round-trips through a file and drives the estimator.
  const std::string path
      = (std::filesystem::temp_directory_path()
         / ("pcl_wgicp_tiny_" + std::to_string(::getpid()) + ".wgnn"))
            .string();
  core::saveModel(core::makeModel(net, core::pointFeatureNames(false), "tiny"), path);
  PointWeightEstimation<pcl::PointXYZ> est;
  est.setModel(path);
  std::remove(path.c_str());
  est.setInputCloud(seq->clouds[0]);
  pcl::PointCloud<PointWeight> w;
  est.compute(w);
  ASSERT_EQ(w.size(), seq->clouds[0]->size());
  float lo = 1.0f, hi = 0.0f;
  for (const auto& p : w) {
    ASSERT_TRUE(p.weight >= 0.0f && p.weight <= 1.0f);
    lo = std::min(lo, p.weight);
    hi = std::max(hi, p.weight);
  }
  EXPECT_GT(hi - lo, 0.3f);
}

// A run killed after an epoch and resumed from its checkpoint ends with exactly the
// model, the history and the Adam state of the uninterrupted run; a damaged checkpoint
// or one of another run is refused with one line.
TEST(Trainer, ResumedRunEndsWithTheUninterruptedModel)
{
  const auto seq = tinyDrive(17, 6);
  train::TrainerOptions options = tinyOptions();
  options.epochs = 3;
  options.decay_patience = 1; // the learning-rate schedule is part of the state
  train::Trainer uninterrupted(options);
  uninterrupted.addTrainingSequence(seq);
  uninterrupted.addValidationSequence(seq);
  core::WeightNetwork<float> expected = initialNetwork(uninterrupted);
  const auto expected_history = uninterrupted.train(expected);
  ASSERT_EQ(expected_history.size(), 4u);

  const std::string path
      = (std::filesystem::temp_directory_path()
         / ("pcl_wgicp_checkpoint_" + std::to_string(::getpid()) + ".ckpt"))
            .string();
  std::remove(path.c_str());
  options.checkpoint_path = path;
  options.resume = true; // no file yet: starts afresh
  struct Killed {
  };
  {
    train::Trainer first(options);
    first.addTrainingSequence(seq);
    first.addValidationSequence(seq);
    core::WeightNetwork<float> net = initialNetwork(first);
    EXPECT_THROW(first.train(net,
                             [](const train::EpochRecord& r) {
                               if (r.epoch == 1)
                                 throw Killed{};
                             }),
                 Killed);
  }
  const train::TrainingCheckpoint saved = train::loadCheckpoint(path);
  ASSERT_EQ(saved.history.size(), 2u) << "epochs 0 and 1 were finished";
  EXPECT_GT(saved.adam_steps, 0);

  train::Trainer second(options);
  second.addTrainingSequence(seq);
  second.addValidationSequence(seq);
  core::WeightNetwork<float> resumed = initialNetwork(second);
  int restored = 0;
  const auto history = second.train(
      resumed, [&restored](const train::EpochRecord& r) { restored += r.restored; });
  EXPECT_EQ(restored, 2);
  EXPECT_TRUE(resumed.getParameters() == expected.getParameters())
      << "max difference "
      << (resumed.getParameters() - expected.getParameters()).cwiseAbs().maxCoeff();
  ASSERT_EQ(history.size(), expected_history.size());
  for (std::size_t e = 0; e < history.size(); ++e) {
    EXPECT_EQ(history[e].epoch, expected_history[e].epoch);
    EXPECT_EQ(history[e].train_loss, expected_history[e].train_loss) << e;
    EXPECT_EQ(history[e].validation.loss, expected_history[e].validation.loss) << e;
    EXPECT_EQ(history[e].learning_rate, expected_history[e].learning_rate) << e;
    EXPECT_EQ(history[e].best, expected_history[e].best) << e;
  }
  const train::TrainingCheckpoint last = train::loadCheckpoint(path);
  EXPECT_EQ(last.history.size(), 4u);

  // Another run's options: refused.
  train::TrainerOptions other = options;
  other.seed += 1;
  train::Trainer wrong(other);
  wrong.addTrainingSequence(seq);
  wrong.addValidationSequence(seq);
  core::WeightNetwork<float> net = initialNetwork(wrong);
  try {
    wrong.train(net);
    ADD_FAILURE() << "resumed another run's checkpoint";
  } catch (const train::CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("another training run"), std::string::npos)
        << e.what();
  }

  // Damaged files: one flipped byte, a truncation.
  std::vector<std::uint8_t> bytes = train::writeCheckpointToBuffer(last);
  bytes[bytes.size() / 2] ^= 0x10;
  EXPECT_THROW(train::readCheckpointFromBuffer(bytes.data(), bytes.size(), "flipped"),
               train::CheckpointError);
  bytes = train::writeCheckpointToBuffer(last);
  for (const std::size_t size : { std::size_t(0), std::size_t(31), bytes.size() - 1 })
    EXPECT_THROW(train::readCheckpointFromBuffer(bytes.data(), size, "cut"),
                 train::CheckpointError)
        << size;
  const train::TrainingCheckpoint again
      = train::readCheckpointFromBuffer(bytes.data(), bytes.size(), "whole");
  EXPECT_TRUE(again.parameters == last.parameters);
  EXPECT_EQ(again.rng_state, last.rng_state);
  std::remove(path.c_str());
  EXPECT_THROW(train::loadCheckpoint(path), train::CheckpointError);
}

// validate() runs the odometry pipeline with cached features; it must give exactly what
// registering each consecutive pair on its own (runPair, constant-velocity guess from
// the truth, every ratio) gives.
TEST(Trainer, ValidationEqualsThePairByPairDefinition)
{
  const auto seq = tinyDrive(23, 5);
  train::TrainerOptions o = tinyOptions();
  o.rejection_ratios = { 0.0, 0.3 };
  train::Trainer trainer(o);
  trainer.addTrainingSequence(seq);
  trainer.addValidationSequence(seq);
  core::WeightNetwork<float> net = initialNetwork(trainer);
  for (const core::WeightNetwork<float>* network :
       { static_cast<const core::WeightNetwork<float>*>(nullptr),
         static_cast<const core::WeightNetwork<float>*>(&net) }) {
    const train::ValidationResult v = trainer.validate(network);
    double loss = 0.0, t_err = 0.0;
    int pairs = 0, failed = 0;
    const std::vector<double> ratios
        = network ? o.rejection_ratios : std::vector<double>{ 0.0 };
    for (std::size_t t = 0; t + 1 < seq->clouds.size(); ++t) {
      const Eigen::Matrix4d guess
          = t == 0 ? Eigen::Matrix4d::Identity() : train::relativePose(*seq, t - 1, t);
      for (const double ratio : ratios) {
        const train::PairResult r = trainer.runPair(network,
                                                    *seq->clouds[t],
                                                    *seq->clouds[t + 1],
                                                    train::relativePose(*seq, t, t + 1),
                                                    guess,
                                                    nullptr,
                                                    ratio);
        ++pairs;
        if (!r.converged || r.loss > o.max_loss) {
          ++failed;
          loss += o.max_loss;
          continue;
        }
        loss += r.loss;
        t_err += r.translation_error;
      }
    }
    EXPECT_EQ(v.pairs, pairs);
    EXPECT_EQ(v.failed, failed);
    EXPECT_EQ(v.loss, loss / pairs) << (network ? "weighted" : "plain");
    EXPECT_NEAR(v.translation_error, t_err / (pairs - failed), 1e-15);
    EXPECT_GT(v.loss, 0.0);
    // A second pass (features cached) is the same.
    EXPECT_EQ(trainer.validate(network).loss, v.loss);
  }
}

// The shipped default model: found without a name, validates on load, matches the
// estimator's geometric features and gives varied weights on a real-looking scan.
TEST(DefaultModel, LoadsValidatesAndRuns)
{
  std::string path;
  ASSERT_NO_THROW(path = resolveModelPath());
  core::Model model;
  ASSERT_NO_THROW(model = core::loadModel(path));
  EXPECT_NO_THROW(core::validateModel(model, path));
  // The default model is a cell model (two stages); the previous, nearest-neighbour
  // model ships beside it.
  EXPECT_EQ(model.feature_names,
            core::pointFeatureNames(false, core::FeatureNeighbourhood::cells));
  EXPECT_EQ(model.architecture, core::NetworkArchitecture());
  core::Model knn;
  ASSERT_NO_THROW(knn = core::loadModel(resolveModelPath("wgicp_knn.wgnn")));
  EXPECT_EQ(knn.feature_names, core::pointFeatureNames(false));
  EXPECT_NE(model.description.find("wgicp_train"), std::string::npos);

  const auto seq = tinyDrive(23, 1);
  PointWeightEstimation<pcl::PointXYZ> est; // no setModel: the default model
  est.setInputCloud(seq->clouds[0]);
  pcl::PointCloud<PointWeight> w;
  est.compute(w);
  ASSERT_EQ(w.size(), seq->clouds[0]->size());
  EXPECT_EQ(est.getModel().parameters, model.parameters);
  double mean = 0.0;
  float lo = 1.0f, hi = 0.0f;
  for (const auto& p : w) {
    ASSERT_TRUE(p.weight >= 0.0f && p.weight <= 1.0f);
    mean += p.weight;
    lo = std::min(lo, p.weight);
    hi = std::max(hi, p.weight);
  }
  mean /= static_cast<double>(w.size());
  EXPECT_GT(hi - lo, 0.5f) << "a trained model separates points";
  EXPECT_GT(mean, 0.2);
  EXPECT_LT(mean, 0.8);
}

} // namespace test_trainer
