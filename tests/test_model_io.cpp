// Model file: bit-exact round trips and one specific, readable error for every
// kind of damage (truncation, flipped bytes, wrong magic/version, shapes, NaN).
#include <pcl_wgicp/core/model_io.h>
#include <pcl_wgicp/core/point_features.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>

// This file's own namespace: the unity build compiles several test files together.
namespace test_model_io
{

using namespace pcl_wgicp::core;

namespace
{

const std::vector<std::string> kNames = pointFeatureNames(false);

Model
makeTestModel()
{
  WeightNetwork<double> net;
  net.initialize(5);
  Eigen::VectorXd mean(10), std(10);
  for (int i = 0; i < 10; ++i) {
    mean(i) = 0.1 * i - 0.3;
    std(i) = 0.5 + 0.25 * i;
  }
  net.setInputStandardization(mean, std);
  return makeModel(net, kNames, "unit-test model");
}

/** Recompute the checksum after a deliberate edit of the payload. */
void
reseal(std::vector<std::uint8_t>& bytes)
{
  const std::uint64_t h
      = fnv1a64(bytes.data() + kModelHeaderSize, bytes.size() - kModelHeaderSize);
  for (int i = 0; i < 8; ++i)
    bytes[24 + i] = static_cast<std::uint8_t>(h >> (8 * i));
}

std::size_t
find(const std::vector<std::uint8_t>& bytes, const void* pattern, std::size_t n)
{
  const auto* p = static_cast<const std::uint8_t*>(pattern);
  const auto it = std::search(bytes.begin(), bytes.end(), p, p + n);
  EXPECT_NE(it, bytes.end()) << "pattern not in the file";
  return static_cast<std::size_t>(it - bytes.begin());
}

std::size_t
findString(const std::vector<std::uint8_t>& bytes, const std::string& s)
{
  return find(bytes, s.data(), s.size());
}

void
putU32(std::vector<std::uint8_t>& bytes, std::size_t at, std::uint32_t v)
{
  for (int i = 0; i < 4; ++i)
    bytes[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}

/** Expect reading bytes to throw a ModelError whose message contains every
 * fragment, reported at the given offset (kNoOffset: any). */
void
expectError(const std::vector<std::uint8_t>& bytes,
            const std::vector<std::string>& fragments,
            std::int64_t offset = ModelError::kNoOffset)
{
  try {
    readModelFromBuffer(bytes, "test.wgnn");
    ADD_FAILURE() << "no error for a damaged file";
  } catch (const ModelError& e) {
    const std::string what = e.what();
    EXPECT_EQ(e.source(), "test.wgnn");
    EXPECT_NE(what.find("test.wgnn"), std::string::npos) << what;
    for (const auto& f : fragments)
      EXPECT_NE(what.find(f), std::string::npos) << "'" << f << "' not in: " << what;
    if (offset != ModelError::kNoOffset) {
      EXPECT_EQ(e.offset(), offset) << what;
      EXPECT_NE(what.find("byte offset " + std::to_string(offset)), std::string::npos)
          << what;
    }
  }
}

bool
bitEqual(const Eigen::VectorXd& a, const Eigen::VectorXd& b)
{
  return a.size() == b.size()
         && std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

} // namespace

TEST(ModelIO, RoundTripIsBitExact)
{
  const Model model = makeTestModel();
  const std::vector<std::uint8_t> bytes = writeModelToBuffer(model);
  const Model back = readModelFromBuffer(bytes);
  EXPECT_EQ(back.architecture, model.architecture);
  EXPECT_EQ(back.feature_names, model.feature_names);
  EXPECT_TRUE(bitEqual(back.feature_mean, model.feature_mean));
  EXPECT_TRUE(bitEqual(back.feature_std, model.feature_std));
  EXPECT_TRUE(bitEqual(back.parameters, model.parameters));
  EXPECT_EQ(back.description, model.description);
  EXPECT_EQ(writeModelToBuffer(back), bytes);

  // Through a file, and from a float network (float -> double -> float is exact).
  WeightNetwork<float> net_f = makeNetwork<float>(model);
  const auto path
      = std::filesystem::temp_directory_path() / "pcl_wgicp_test_model.wgnn";
  saveModel(makeModel(net_f, kNames), path.string());
  const WeightNetwork<float> loaded = makeNetwork<float>(loadModel(path.string()));
  EXPECT_EQ(loaded.getParameters(), net_f.getParameters());
  EXPECT_EQ(loaded.getInputMean(), net_f.getInputMean());
  EXPECT_EQ(loaded.getInputStd(), net_f.getInputStd());
  std::filesystem::remove(path);
}

TEST(ModelIO, RoundTripOtherArchitecture)
{
  NetworkArchitecture arch;
  arch.input_dim = 3;
  arch.point_layers = { 4 };
  arch.head_layers = { 5, 2, 1 };
  arch.leaky_slope = 0.2;
  WeightNetwork<double> net(arch);
  net.initialize(9);
  const Model model = makeModel(net, { "a", "b", "c" });
  const Model back = readModelFromBuffer(writeModelToBuffer(model));
  EXPECT_EQ(back.architecture, arch);
  EXPECT_TRUE(bitEqual(back.parameters, model.parameters));
}

TEST(ModelIO, TruncatedFiles)
{
  const std::vector<std::uint8_t> bytes = writeModelToBuffer(makeTestModel());
  for (const std::size_t n : { std::size_t(0), std::size_t(5), std::size_t(20) }) {
    SCOPED_TRACE(n);
    expectError({ bytes.begin(), bytes.begin() + n },
                { "truncated", "shorter than the 32-byte header" },
                static_cast<std::int64_t>(n));
  }
  const std::string payload = std::to_string(bytes.size() - kModelHeaderSize);
  for (const std::size_t n :
       { std::size_t(32), std::size_t(100), bytes.size() / 2, bytes.size() - 1 }) {
    SCOPED_TRACE(n);
    expectError({ bytes.begin(), bytes.begin() + n },
                { "truncated",
                  "declares a " + payload + "-byte payload",
                  "only " + std::to_string(n - 32) + " bytes" },
                static_cast<std::int64_t>(n));
  }
}

TEST(ModelIO, TrailingBytes)
{
  std::vector<std::uint8_t> bytes = writeModelToBuffer(makeTestModel());
  const std::size_t size = bytes.size();
  bytes.push_back(0);
  bytes.push_back(1);
  expectError(bytes, { "2 unexpected bytes after" }, static_cast<std::int64_t>(size));
}

TEST(ModelIO, FlippedBytesFailTheChecksum)
{
  const std::vector<std::uint8_t> good = writeModelToBuffer(makeTestModel());
  for (const std::size_t at : { std::size_t(32),
                                std::size_t(33),
                                good.size() / 3,
                                good.size() / 2,
                                good.size() - 1 }) {
    SCOPED_TRACE(at);
    std::vector<std::uint8_t> bytes = good;
    bytes[at] ^= 0x10;
    expectError(bytes, { "checksum mismatch", "corrupt" }, 24);
  }
  std::vector<std::uint8_t> bytes = good;
  bytes[27] ^= 0x01; // in the stored checksum itself
  expectError(bytes, { "checksum mismatch" }, 24);
}

TEST(ModelIO, WrongMagicAndVersion)
{
  const std::vector<std::uint8_t> good = writeModelToBuffer(makeTestModel());
  std::vector<std::uint8_t> bytes = good;
  bytes[0] = 'P';
  bytes[1] = 'K';
  expectError(bytes,
              { "not a pcl_wgicp model file", "\"PKICPNET\"", "expected \"WGICPNET\"" },
              0);

  bytes = good;
  putU32(bytes, 8, 2);
  expectError(bytes, { "unsupported format version 2", "reads version 1" }, 8);

  bytes = good;
  putU32(bytes, 12, 7);
  expectError(bytes, { "reserved header field is 7" }, 12);

  const std::string text = "# not a model, a text file\n";
  expectError({ text.begin(), text.end() }, { "not a pcl_wgicp model file" }, 0);
}

TEST(ModelIO, ShapeMismatches)
{
  const std::vector<std::uint8_t> good = writeModelToBuffer(makeTestModel());

  // A weight tensor whose stored shape disagrees with the architecture.
  std::vector<std::uint8_t> bytes = good;
  const std::size_t name = findString(bytes, "point.1.weight");
  const std::size_t shape = name + 14 + 4; // after the name and the dtype code
  putU32(bytes, shape + 4, 63);            // dims[0]: 64 -> 63
  reseal(bytes);
  expectError(bytes,
              { "tensor 'point.1.weight' has shape [63, 32]", "needs [64, 32]" },
              static_cast<std::int64_t>(shape));

  // The architecture says 11 inputs but 10 features follow.
  bytes = good;
  putU32(bytes, kModelHeaderSize, 11);
  reseal(bytes);
  expectError(bytes, { "10 input features listed", "11 inputs" });

  // A layer size changed: the tensors no longer fit.
  bytes = good;
  putU32(bytes, kModelHeaderSize + 8, 31); // first point layer 32 -> 31
  reseal(bytes);
  expectError(bytes,
              { "tensor 'point.0.weight' has shape [32, 10]", "needs [31, 10]" });

  // A bias tensor with the wrong rank.
  bytes = good;
  const std::size_t bias = findString(bytes, "head.2.bias");
  putU32(bytes, bias + 11 + 4, 2);
  reseal(bytes);
  expectError(bytes, { "tensor 'head.2.bias' has shape" });

  // An output layer of 2 is no valid weight network.
  bytes = good;
  const std::size_t head_count = kModelHeaderSize + 4 + 4 + 2 * 4;
  putU32(bytes, head_count + 4 + 8, 2);
  reseal(bytes);
  expectError(bytes,
              { "invalid architecture", "last head layer has 2 outputs" },
              static_cast<std::int64_t>(kModelHeaderSize));

  // Tensors out of order.
  bytes = good;
  const std::size_t first = findString(bytes, "point.0.weight");
  bytes[first + 6] = '1'; // "point.1.weight" where point.0.weight belongs
  reseal(bytes);
  expectError(bytes,
              { "tensor \"point.1.weight\" found where 'point.0.weight' belongs" },
              static_cast<std::int64_t>(first - 4));
}

TEST(ModelIO, ForgedLengthsStayInBounds)
{
  // A checksum-valid file whose description claims more bytes than there are.
  std::vector<std::uint8_t> bytes = writeModelToBuffer(makeTestModel());
  const std::size_t desc = findString(bytes, "unit-test model") - 4;
  putU32(bytes, desc, 1000);
  reseal(bytes);
  expectError(bytes,
              { "payload ends inside description", "needs 1000 bytes, 15 left" },
              static_cast<std::int64_t>(desc + 4));
  // A huge count is rejected before anything is allocated.
  putU32(bytes, desc, 0xffffffffu);
  reseal(bytes);
  expectError(bytes,
              { "length of description is 4294967295" },
              static_cast<std::int64_t>(desc));
}

TEST(ModelIO, NonFiniteValues)
{
  Model model = makeTestModel();
  const NetworkArchitecture& arch = model.architecture;
  // head.1.weight is 32 x 64, column-major in memory: element [5, 7].
  const Eigen::Index at = arch.weightOffset(3) + 5 + 7 * 32;
  const double sentinel = 1234.5678;
  model.parameters(at) = sentinel;
  const std::vector<std::uint8_t> good = writeModelToBuffer(model);
  const std::size_t pos = find(good, &sentinel, sizeof sentinel);

  for (const double bad : { std::numeric_limits<double>::quiet_NaN(),
                            std::numeric_limits<double>::infinity() }) {
    std::vector<std::uint8_t> bytes = good;
    std::memcpy(bytes.data() + pos, &bad, sizeof bad);
    reseal(bytes);
    expectError(bytes,
                { "tensor 'head.1.weight' holds",
                  std::isnan(bad) ? "NaN" : "infinity",
                  "element [5, 7]" },
                static_cast<std::int64_t>(pos));
  }

  // A zero standard deviation.
  std::vector<std::uint8_t> bytes = good;
  const std::size_t feature = findString(bytes, "planarity");
  const double zero = 0.0;
  std::memcpy(bytes.data() + feature + 9 + 8, &zero, sizeof zero);
  reseal(bytes);
  expectError(bytes,
              { "std of feature 'planarity'", "finite and positive" },
              static_cast<std::int64_t>(feature + 17));

  // Writing refuses a NaN model outright.
  model.parameters(3) = std::numeric_limits<double>::quiet_NaN();
  try {
    writeModelToBuffer(model);
    ADD_FAILURE() << "a NaN model was written";
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("NaN"), std::string::npos) << e.what();
  }
}

TEST(ModelIO, MissingFileAndBadFeatureNames)
{
  try {
    loadModel("/nonexistent/dir/model.wgnn");
    ADD_FAILURE() << "no error for a missing file";
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/model.wgnn"),
              std::string::npos);
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos) << e.what();
  }
  Model model = makeTestModel();
  model.feature_names[2] = "x";
  EXPECT_THROW(writeModelToBuffer(model), ModelError);
  model.feature_names[2] = "z axis";
  EXPECT_THROW(writeModelToBuffer(model), ModelError);
  model.feature_names.pop_back();
  EXPECT_THROW(writeModelToBuffer(model), ModelError);
}

TEST(ModelIO, LayoutMatchesDocsModelFormat)
{
  // The worked numbers in docs/MODEL_FORMAT.md, for the default architecture.
  Model model = makeTestModel();
  model.description.clear();
  std::vector<std::uint8_t> bytes = writeModelToBuffer(model);
  ASSERT_EQ(bytes.size(), 32u + 103302u);
  EXPECT_EQ(std::string(bytes.begin(), bytes.begin() + 8), "WGICPNET");
  EXPECT_EQ(bytes[8], 1);
  std::uint64_t payload = 0;
  for (int i = 0; i < 8; ++i)
    payload |= static_cast<std::uint64_t>(bytes[16 + i]) << (8 * i);
  EXPECT_EQ(payload, 103302u);
  EXPECT_EQ(findString(bytes, "point.1.weight") + 14 + 4, 3262u);
  // head.1.weight [5, 7] is stored row-major at 88955.
  double v;
  std::memcpy(&v, bytes.data() + 88955, sizeof v);
  const NetworkArchitecture& arch = model.architecture;
  EXPECT_EQ(v, model.parameters(arch.weightOffset(3) + 5 + 7 * 32));
  // Truncation example: half the payload.
  expectError({ bytes.begin(), bytes.begin() + 32 + 51617 },
              { "declares a 103302-byte payload but only 51617 bytes follow it" },
              51649);
}

} // namespace test_model_io
