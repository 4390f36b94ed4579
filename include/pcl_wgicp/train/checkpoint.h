/**
 * Training checkpoints: the complete state of a Trainer::train run at the end of an
 * epoch, so that a run killed at any moment continues from its last finished epoch and
 * ends with exactly the model an uninterrupted run gives.
 *
 * The file: 8 magic bytes "WGICPCKP", the format version (u32), 4 reserved bytes, the
 * payload size (u64) and the payload's FNV-1a-64 checksum (u64), then the payload, all
 * little-endian. It is written through a temporary name and renamed (common/
 * atomic_file.h), so the file under the checkpoint's name is always a whole one.
 */
#pragma once

#include <pcl_wgicp/train/trainer.h>

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace train
{

/** \brief A checkpoint that cannot be read, is damaged or belongs to another run.
 * what() is one line naming the file. */
class CheckpointError : public std::runtime_error
{
public:
  using std::runtime_error::runtime_error;
};

/** \brief The checkpoint format version this library writes and reads. */
constexpr std::uint32_t kCheckpointFormatVersion = 1;

/** \brief Everything train() needs to go on where an epoch ended. */
struct TrainingCheckpoint {
  /** \brief The run it belongs to: options, data and network (Trainer computes it);
   * a resume with anything else is refused. */
  std::uint64_t fingerprint = 0;
  bool finished = false; ///< early stopping ended the run
  int since_best = 0;    ///< epochs since the best validation
  double best_loss = std::numeric_limits<double>::infinity(); ///< best validation loss
  std::vector<EpochRecord> history;   ///< every epoch so far; back() is the last one
  Eigen::VectorXf parameters;         ///< the network's parameters now
  Eigen::VectorXf best_parameters;    ///< those of the best validation epoch
  Eigen::VectorXf adam_first_moment;  ///< Adam's m
  Eigen::VectorXf adam_second_moment; ///< Adam's v
  std::int64_t adam_steps = 0;        ///< Adam's t
  double learning_rate = 0.0;         ///< Adam's step size (after the decays so far)
  std::string rng_state;              ///< the pair-order/augmentation generator
  std::vector<PairIndex> pairs;       ///< the training pairs in their current order
  std::uint64_t cursor = 0;           ///< the next pair to draw
};

/** \brief The checkpoint file's bytes. */
std::vector<std::uint8_t> writeCheckpointToBuffer(const TrainingCheckpoint& checkpoint);

/** \brief Parse and validate checkpoint bytes.
 * \param[in] source name used in error messages
 * \throws CheckpointError for a wrong magic or version, a size or checksum mismatch,
 * truncation, inconsistent sizes or non-finite parameters */
TrainingCheckpoint readCheckpointFromBuffer(const std::uint8_t* data,
                                            std::size_t size,
                                            const std::string& source);

/** \brief Write a checkpoint file (temporary name, then rename).
 * \throws CheckpointError */
void saveCheckpoint(const TrainingCheckpoint& checkpoint, const std::string& path);

/** \brief Read and validate a checkpoint file. \throws CheckpointError */
TrainingCheckpoint loadCheckpoint(const std::string& path);

} // namespace train
} // namespace pcl_wgicp
