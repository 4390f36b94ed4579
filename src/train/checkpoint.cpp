// Training checkpoints (train/checkpoint.h).
#include <pcl_wgicp/train/checkpoint.h>

#include <pcl_wgicp/common/atomic_file.h>
#include <pcl_wgicp/common/little_endian.h>
#include <pcl_wgicp/core/model_io.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>

namespace pcl_wgicp
{
namespace train
{

namespace
{

constexpr char kMagic[8] = { 'W', 'G', 'I', 'C', 'P', 'C', 'K', 'P' };
constexpr std::size_t kHeaderSize = 32;

/** A checkpoint's payload: u64-length-prefixed text and float vectors. */
class PayloadWriter : public common::LittleEndianWriter
{
public:
  void i64(std::int64_t v)
  {
    u64(static_cast<std::uint64_t>(v));
  }
  void text(const std::string& s)
  {
    u64(s.size());
    raw(s);
  }
  void vector(const Eigen::VectorXf& v)
  {
    u64(static_cast<std::uint64_t>(v.size()));
    for (Eigen::Index i = 0; i < v.size(); ++i)
      f32(v(i));
  }
};

/** Bounds-checked reading of a payload; every problem is one CheckpointError. */
class PayloadReader
{
public:
  PayloadReader(const std::uint8_t* data, std::size_t size, const std::string& source)
      : data_(data), size_(size), source_(source)
  {
  }

  [[noreturn]] void fail(const std::string& what) const
  {
    throw CheckpointError(source_ + ": not a valid training checkpoint: " + what
                          + " (payload byte " + std::to_string(offset_) + ")");
  }
  void need(std::uint64_t n) const
  {
    if (n > size_ - offset_)
      fail("truncated");
  }
  std::uint64_t u64()
  {
    need(8);
    offset_ += 8;
    return common::loadU64(data_ + offset_ - 8);
  }
  std::int64_t i64()
  {
    return static_cast<std::int64_t>(u64());
  }
  int count(std::int64_t limit, const char* what)
  {
    const std::int64_t v = i64();
    if (v < 0 || v > limit)
      fail(std::string(what) + " out of range");
    return static_cast<int>(v);
  }
  double f64()
  {
    need(8);
    offset_ += 8;
    return common::loadF64(data_ + offset_ - 8);
  }
  double finite(const char* what)
  {
    const double v = f64();
    if (!std::isfinite(v))
      fail(std::string(what) + " is not finite");
    return v;
  }
  std::string text()
  {
    const std::uint64_t n = u64();
    need(n);
    std::string s(reinterpret_cast<const char*>(data_ + offset_),
                  static_cast<std::size_t>(n));
    offset_ += static_cast<std::size_t>(n);
    return s;
  }
  Eigen::VectorXf vector(const char* what)
  {
    const std::uint64_t n = u64();
    if (n > (size_ - offset_) / 4)
      fail("truncated");
    Eigen::VectorXf v(static_cast<Eigen::Index>(n));
    for (std::uint64_t i = 0; i < n; ++i) {
      const float f = common::loadF32(data_ + offset_);
      offset_ += 4;
      if (!std::isfinite(f))
        fail(std::string(what) + " has a non-finite value");
      v(static_cast<Eigen::Index>(i)) = f;
    }
    return v;
  }
  bool atEnd() const
  {
    return offset_ == size_;
  }

private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t offset_ = 0;
  const std::string& source_;
};

constexpr std::int64_t kMaxCount = std::int64_t(1) << 31;

void
writeRecord(PayloadWriter& w, const EpochRecord& r)
{
  w.i64(r.epoch);
  w.f64(r.train_loss);
  w.i64(r.train_pairs);
  w.i64(r.skipped_not_converged);
  w.i64(r.skipped_no_gradient);
  w.i64(r.skipped_failed);
  w.f64(r.validation.loss);
  w.f64(r.validation.translation_error);
  w.f64(r.validation.rotation_error);
  w.i64(r.validation.pairs);
  w.i64(r.validation.failed);
  w.u64(r.validation.sequence_translation_error.size());
  for (const double e : r.validation.sequence_translation_error)
    w.f64(e);
  w.u64(r.best ? 1 : 0);
  w.f64(r.learning_rate);
  w.f64(r.seconds);
}

EpochRecord
readRecord(PayloadReader& r)
{
  EpochRecord e;
  e.epoch = r.count(kMaxCount, "an epoch number");
  e.train_loss = r.f64();
  e.train_pairs = r.count(kMaxCount, "a pair count");
  e.skipped_not_converged = r.count(kMaxCount, "a pair count");
  e.skipped_no_gradient = r.count(kMaxCount, "a pair count");
  e.skipped_failed = r.count(kMaxCount, "a pair count");
  e.validation.loss = r.f64();
  e.validation.translation_error = r.f64();
  e.validation.rotation_error = r.f64();
  e.validation.pairs = r.count(kMaxCount, "a pair count");
  e.validation.failed = r.count(kMaxCount, "a pair count");
  const int sequences = r.count(1 << 20, "a sequence count");
  for (int s = 0; s < sequences; ++s)
    e.validation.sequence_translation_error.push_back(r.f64());
  e.best = r.u64() != 0;
  e.learning_rate = r.finite("a learning rate");
  e.seconds = r.f64();
  return e;
}

} // namespace

std::vector<std::uint8_t>
writeCheckpointToBuffer(const TrainingCheckpoint& c)
{
  PayloadWriter w;
  w.u64(c.fingerprint);
  w.u64(c.finished ? 1 : 0);
  w.i64(c.since_best);
  w.f64(c.best_loss);
  w.u64(c.history.size());
  for (const EpochRecord& r : c.history)
    writeRecord(w, r);
  w.vector(c.parameters);
  w.vector(c.best_parameters);
  w.vector(c.adam_first_moment);
  w.vector(c.adam_second_moment);
  w.i64(c.adam_steps);
  w.f64(c.learning_rate);
  w.text(c.rng_state);
  w.u64(c.pairs.size());
  for (const PairIndex& p : c.pairs) {
    w.u64(p.sequence);
    w.u64(p.target);
    w.u64(p.source);
  }
  w.u64(c.cursor);

  const std::vector<std::uint8_t>& payload = w.bytes();
  common::LittleEndianWriter file;
  file.raw(std::string(kMagic, sizeof kMagic));
  file.u32(kCheckpointFormatVersion);
  file.u32(0); // reserved
  file.u64(payload.size());
  file.u64(core::fnv1a64(payload.data(), payload.size()));
  file.bytes().insert(file.bytes().end(), payload.begin(), payload.end());
  return std::move(file.bytes());
}

TrainingCheckpoint
readCheckpointFromBuffer(const std::uint8_t* data,
                         std::size_t size,
                         const std::string& source)
{
  const auto fail = [&source](const std::string& what) {
    throw CheckpointError(source + ": not a valid training checkpoint: " + what);
  };
  if (size < kHeaderSize)
    fail("shorter than its 32-byte header");
  if (std::memcmp(data, kMagic, sizeof kMagic) != 0)
    fail("wrong magic bytes");
  const std::uint32_t version = common::loadU32(data + 8);
  const std::uint64_t payload = common::loadU64(data + 16);
  const std::uint64_t checksum = common::loadU64(data + 24);
  if (version != kCheckpointFormatVersion)
    fail("format version " + std::to_string(version) + ", this library reads "
         + std::to_string(kCheckpointFormatVersion));
  if (payload != size - kHeaderSize)
    fail("the header gives " + std::to_string(payload) + " payload bytes, the file has "
         + std::to_string(size - kHeaderSize) + " (truncated?)");
  if (core::fnv1a64(data + kHeaderSize, size - kHeaderSize) != checksum)
    fail("checksum mismatch (the file is damaged)");

  PayloadReader r(data + kHeaderSize, size - kHeaderSize, source);
  TrainingCheckpoint c;
  c.fingerprint = r.u64();
  c.finished = r.u64() != 0;
  c.since_best = r.count(kMaxCount, "epochs since the best");
  c.best_loss = r.f64();
  const int records = r.count(1 << 20, "the epoch count");
  for (int e = 0; e < records; ++e)
    c.history.push_back(readRecord(r));
  if (c.history.empty())
    r.fail("no epoch");
  c.parameters = r.vector("the parameters");
  c.best_parameters = r.vector("the best parameters");
  c.adam_first_moment = r.vector("Adam's first moment");
  c.adam_second_moment = r.vector("Adam's second moment");
  const Eigen::Index n = c.parameters.size();
  if (c.best_parameters.size() != n || c.adam_first_moment.size() != n
      || c.adam_second_moment.size() != n)
    r.fail("the parameter vectors differ in size");
  c.adam_steps = r.i64();
  if (c.adam_steps < 0)
    r.fail("a negative Adam step count");
  c.learning_rate = r.finite("the learning rate");
  c.rng_state = r.text();
  const int pairs = r.count(kMaxCount, "the pair count");
  for (int p = 0; p < pairs; ++p) {
    PairIndex pair;
    pair.sequence = static_cast<std::size_t>(r.u64());
    pair.target = static_cast<std::size_t>(r.u64());
    pair.source = static_cast<std::size_t>(r.u64());
    c.pairs.push_back(pair);
  }
  c.cursor = r.u64();
  if (c.cursor > c.pairs.size())
    r.fail("the pair cursor is past the pairs");
  if (!r.atEnd())
    r.fail("bytes after the last field");
  return c;
}

void
saveCheckpoint(const TrainingCheckpoint& checkpoint, const std::string& path)
{
  const std::vector<std::uint8_t> bytes = writeCheckpointToBuffer(checkpoint);
  common::writeStreamAtomically<CheckpointError>(
      path,
      [&bytes](std::ostream& out) {
        out.write(reinterpret_cast<const char*>(bytes.data()),
                  static_cast<std::streamsize>(bytes.size()));
      },
      true);
}

TrainingCheckpoint
loadCheckpoint(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  if (!in)
    throw CheckpointError(path + ": cannot open the training checkpoint");
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                        std::istreambuf_iterator<char>());
  if (in.bad())
    throw CheckpointError(path + ": cannot read the training checkpoint");
  return readCheckpointFromBuffer(bytes.data(), bytes.size(), path);
}

} // namespace train
} // namespace pcl_wgicp
