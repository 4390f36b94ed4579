/**
 * End-to-end training of the weight network through the differentiable registration
 * (docs/ARCHITECTURE.md §2 and §4).
 *
 * One training pair is a target scan t and a source scan t + s of a sequence with
 * poses. For each pair:
 *   augment      the same random rotation about the vertical axis for both scans,
 *                point dropout, range noise; identity or constant-velocity guess
 *   features     neighbourhoods, covariances and network inputs (computeCloudFeatures)
 *   network      w = net(features) for both scans
 *   rejection    w' = sigmoid((w - mean w) / std w) per scan (the differentiable
 * rejection) register     WGICP with weights w', soft correspondences, to tight
 * convergence loss         L = |T* - T_gt|_F (smoothed) backward     implicit gradient
 * dL/dw' (backpropagate), rejection VJP, network backward Pairs that do not converge,
 * whose gradient is refused (not tight, ill-conditioned) or whose registration failed
 * outright (loss above a limit) are skipped and counted. Gradients of a mini-batch are
 * summed in pair order, clipped and applied with Adam.
 *
 * Validation runs the deployed pipeline (no augmentation, constant-velocity guesses,
 * weights w' exactly as PointWeightEstimation outputs them) on held-out sequences;
 * the parameters with the lowest validation loss are kept (early stopping).
 * Everything is seeded: a run with the same options and data gives the same model,
 * for any thread count.
 */
#pragma once

#include <pcl_wgicp/core/weight_network.h>
#include <pcl_wgicp/train/dataset.h>

#include <Eigen/Core>

#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace train
{

/** \brief Everything a training run is parameterised by. */
struct TrainerOptions {
  // --- schedule ---
  std::uint32_t seed = 1; ///< pair order, augmentation (the network's init is separate)
  int epochs = 20;        ///< upper bound on epochs
  int pairs_per_epoch = 0;     ///< pairs drawn per epoch; 0 = every pair once
  int batch_size = 4;          ///< pairs per Adam step
  double learning_rate = 1e-3; ///< Adam step size
  double gradient_clip
      = 1.0;                ///< the batch gradient's norm is clipped to this (0 = off)
  int patience = 4;         ///< stop after this many epochs without a better validation
  int decay_patience = 2;   ///< halve the learning rate after this many (0 = never)
  double max_minutes = 0.0; ///< stop after this wall time (0 = no limit)
  std::vector<int> frame_steps{ 1, 2, 3 }; ///< pairs (t, t + s)
  // --- registration (training and validation) ---
  int k_neighbours = 20; ///< covariance neighbourhood
  /** \brief Where the network's shape features come from: the cell blocks (default;
   * the weights then cost no k-NN search at inference) or the k nearest neighbours. */
  core::FeatureNeighbourhood feature_neighbourhood = core::FeatureNeighbourhood::cells;
  int soft_correspondences = 3; ///< k_d
  double soft_scale = 0.5;      ///< tau, metres
  double max_correspondence_distance = 1.5;
  int max_iterations = 60; ///< training pairs (validation: the registration's defaults)
  double epsilon = 1e-10;  ///< training pairs' transformation and rotation epsilon
                          ///< (tight); validation runs with the registration's defaults
  double max_loss = 0.5; ///< pairs with a larger loss failed to register: skipped
  /** \brief Hard rejection ratios drawn uniformly per training pair (on top of the soft
   * rejection), so the weights also learn to work when the lowest are dropped as at
   * inference; validation averages the same ratios. Default {0} (soft only). */
  std::vector<double> rejection_ratios{ 0.0 };
  // --- augmentation (training only) ---
  bool augment = true;
  double yaw_range_deg = 180.0;            ///< uniform in [-yaw, yaw]
  double dropout = 0.1;                    ///< fraction of points dropped, per scan
  double range_noise = 0.01;               ///< metres, along each point's ray
  double identity_guess_probability = 0.3; ///< else constant velocity
  // --- compute ---
  int threads = 0; ///< 0 = all cores; results do not depend on it
  // --- checkpoints (train/checkpoint.h) ---
  /** \brief When set, the whole training state is written here after every epoch
   * (through a temporary name, so a killed run never leaves half a file). */
  std::string checkpoint_path;
  /** \brief Continue from checkpoint_path when that file exists: the run ends with
   * exactly the model of an uninterrupted run. The checkpoint must come from the same
   * options (threads, epochs and max_minutes aside), data and initial network, else
   * train() throws CheckpointError. Requires checkpoint_path. */
  bool resume = false;
};

/** \brief Outcome of one pair. */
struct PairResult {
  bool converged = false;         ///< registration converged
  bool has_gradient = false;      ///< the implicit gradient was available (training)
  double loss = 0.0;              ///< |T* - T_gt|_F (smoothed)
  double translation_error = 0.0; ///< metres, |t(T_gt^-1 T*)|
  double rotation_error = 0.0;    ///< degrees
};

/** \brief Validation summary over the held-out pairs. */
struct ValidationResult {
  double loss = 0.0;              ///< mean loss of the converged pairs
  double translation_error = 0.0; ///< mean, metres
  double rotation_error = 0.0;    ///< mean, degrees
  int pairs = 0;                  ///< pairs evaluated
  int failed = 0; ///< not converged or above max_loss (counted at max_loss)
  /** \brief Mean translation error of each validation sequence (metres, converged
   * pairs). */
  std::vector<double> sequence_translation_error;
};

/** \brief One epoch's log line. */
struct EpochRecord {
  int epoch = 0;
  double train_loss = 0.0; ///< mean loss of the pairs that gave a gradient
  int train_pairs = 0;     ///< pairs that gave a gradient
  int skipped_not_converged = 0;
  int skipped_no_gradient = 0; ///< refused: not tight enough or ill-conditioned
  int skipped_failed = 0;      ///< converged with a loss above max_loss
  ValidationResult validation;
  bool best = false;          ///< the best validation so far (parameters kept)
  double learning_rate = 0.0; ///< Adam's step size after this epoch
  double seconds = 0.0;       ///< wall time since the start of training
  /** \brief Read back from a checkpoint by a resumed run (train() passes these
   * records to on_epoch before it trains on). */
  bool restored = false;
};

/** \brief A training pair: frames target and source = target + step of a sequence. */
struct PairIndex {
  std::size_t sequence = 0;
  std::size_t target = 0;
  std::size_t source = 0;
};

/** \brief The training loop. Not thread-safe; one run at a time. */
class Trainer
{
public:
  explicit Trainer(const TrainerOptions& options);
  ~Trainer();
  Trainer(const Trainer&) = delete;
  Trainer& operator=(const Trainer&) = delete;

  /** \brief A sequence to draw training pairs from. */
  void addTrainingSequence(std::shared_ptr<const Sequence> sequence);

  /** \brief A held-out sequence for validation (consecutive pairs, s = 1). */
  void addValidationSequence(std::shared_ptr<const Sequence> sequence);

  /** \brief Number of training pairs (all sequences, all frame steps). */
  std::size_t numTrainingPairs() const;

  /** \brief Mean and standard deviation of every network input over the training
   * clouds (without augmentation), for WeightNetwork::setInputStandardization.
   * \throws std::runtime_error when there is no training cloud */
  void inputStatistics(Eigen::VectorXf& mean, Eigen::VectorXf& stddev) const;

  /** \brief One pair through the pipeline.
   * \param[in] network the weights (parameters and standardisation); nullptr = plain
   *            GICP (every weight 1)
   * \param[in] target, source the scans (finite points)
   * \param[in] T_gt T_target_source
   * \param[in] guess initial T_target_source
   * \param[out] gradient when not null and the gradient exists: dL/dparameters is
   *             ADDED to it (it must have the network's parameter count)
   * \param[in] rejection_ratio hard rejection of the lowest-weighted points (rejected
   *             points get no gradient)
   */
  PairResult runPair(const core::WeightNetwork<float>* network,
                     const Cloud& target,
                     const Cloud& source,
                     const Eigen::Matrix4d& T_gt,
                     const Eigen::Matrix4d& guess,
                     Eigen::VectorXf* gradient,
                     double rejection_ratio = 0.0);

  /** \brief Validation of network (nullptr = plain GICP) on the held-out sequences,
   * averaged over the options' rejection ratios (plain GICP: ratio 0 only). */
  ValidationResult validate(const core::WeightNetwork<float>* network);

  /** \brief Train network in place; on return it holds the parameters of the best
   * validation epoch (the last epoch's when there is no validation data). The network
   * takes the core::kNumGeometricFeatures geometric features (no intensity); set its
   * input standardisation first (inputStatistics). \throws std::invalid_argument for
   * another input size, std::runtime_error when there are no training pairs
   * \param[in] on_epoch called after each epoch (logging), may be empty
   * \param[in] on_pair called after each pair with (done, of, running mean loss), may
   * be empty \return one record per epoch; record 0 is the untrained network's
   * validation. With options().checkpoint_path set, the state is saved after every
   * epoch; with resume, a run continues from it (\throws train::CheckpointError for a
   * damaged checkpoint or one of another run). max_minutes limits each call (a resumed
   * run gets its budget anew), the records' seconds count the whole run. */
  std::vector<EpochRecord>
  train(core::WeightNetwork<float>& network,
        const std::function<void(const EpochRecord&)>& on_epoch = {},
        const std::function<void(int, int, double)>& on_pair = {});

  /** \brief The options in use. */
  const TrainerOptions& getOptions() const
  {
    return options_;
  }

private:
  struct Impl;
  struct ValidationFrame;

  /** The features of validation sequence s, computed on first use. */
  const std::vector<ValidationFrame>& validationFrames(std::size_t s);

  /** Odometry over validation sequence s at each ratio: results[t][r] for pair (t,
   * t+1). */
  std::vector<std::vector<PairResult>>
  validateSequence(const core::WeightNetwork<float>* network,
                   std::size_t s,
                   const std::vector<double>& ratios);

  std::unique_ptr<Impl> impl_;
  TrainerOptions options_;
};

/** \brief The weights the registration uses for one cloud: the network's output
 * passed through the rejection transform sigmoid((w - mean) / std) (what training
 * optimises and PointWeightEstimation outputs by default). */
std::vector<float> deployedWeights(core::WeightNetwork<float>& network,
                                   const Eigen::MatrixXf& features);

} // namespace train
} // namespace pcl_wgicp
