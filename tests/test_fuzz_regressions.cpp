// The fuzz corpus and every input a fuzzer ever crashed a reader with
// (fuzz/regressions/), replayed through the public readers in the ordinary build: each
// file either loads or is rejected with the reader's one error type and a one-line
// message that names the file. scripts/fuzz_replay.sh replays the same files under ASan
// + UBSan.
#include <pcl_wgicp/core/model_io.h>
#include <pcl_wgicp/io/sequence.h>

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <vector>

// This file's own namespace: the unity build compiles several test files together.
namespace test_fuzz_regressions
{

namespace fs = std::filesystem;

namespace
{

/** fuzz/ of the source tree: $PCL_WGICP_FUZZ_DIR, else found from this file's name,
 * which is relative to the build folder of this test when ccache rewrites paths
 * (base_dir). */
fs::path
fuzzDir()
{
  if (const char* env = std::getenv("PCL_WGICP_FUZZ_DIR"))
    return env;
  fs::path source(__FILE__);
  if (source.is_relative()) {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    source = exe.parent_path() / source;
  }
  return source.lexically_normal().parent_path().parent_path() / "fuzz";
}

const fs::path kFuzzDir = fuzzDir();

std::vector<fs::path>
inputsOf(const std::string& target)
{
  std::vector<fs::path> files;
  for (const char* kind : { "corpus", "regressions" }) {
    const fs::path dir = kFuzzDir / kind / target;
    if (!fs::is_directory(dir))
      continue;
    for (const auto& entry : fs::directory_iterator(dir))
      if (entry.is_regular_file())
        files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

/** What a reader did with one file. */
struct Outcome {
  bool loaded = false;
  std::string error; ///< what() when rejected
};

template <typename Error>
Outcome
attempt(const std::function<void()>& read)
{
  Outcome outcome;
  try {
    read();
    outcome.loaded = true;
  } catch (const Error& e) {
    outcome.error = e.what();
  }
  return outcome;
}

void
expectCleanOutcome(const fs::path& file, const Outcome& outcome)
{
  if (outcome.loaded)
    return;
  EXPECT_EQ(outcome.error.find('\n'), std::string::npos) << outcome.error;
  EXPECT_NE(outcome.error.find(file.filename().string()), std::string::npos)
      << outcome.error;
}

/** Replays a target's files; returns how many loaded and how many were rejected. */
std::pair<int, int>
replay(const std::string& target,
       const std::function<Outcome(const std::string&)>& read)
{
  int loaded = 0, rejected = 0;
  for (const fs::path& file : inputsOf(target)) {
    SCOPED_TRACE(file.string());
    const Outcome outcome = read(file.string());
    expectCleanOutcome(file, outcome);
    (outcome.loaded ? loaded : rejected)++;
  }
  return { loaded, rejected };
}

// Every corpus holds valid files and broken ones: both outcomes must occur.
void
expectBothOutcomes(const std::pair<int, int>& counts)
{
  EXPECT_GT(counts.first, 0) << "no file of the corpus loaded";
  EXPECT_GT(counts.second, 0) << "no file of the corpus was rejected";
}

TEST(FuzzRegressions, PcdCorpus)
{
  expectBothOutcomes(replay("fuzz_pcd", [](const std::string& path) {
    return attempt<pcl_wgicp::SequenceError>([&] { pcl_wgicp::loadPcd(path); });
  }));
}

TEST(FuzzRegressions, KittiBinCorpus)
{
  expectBothOutcomes(replay("fuzz_kitti_bin", [](const std::string& path) {
    return attempt<pcl_wgicp::SequenceError>([&] { pcl_wgicp::loadKittiBin(path); });
  }));
}

TEST(FuzzRegressions, KittiPosesCorpus)
{
  expectBothOutcomes(replay("fuzz_kitti_poses", [](const std::string& path) {
    return attempt<pcl_wgicp::SequenceError>([&] { pcl_wgicp::loadKittiPoses(path); });
  }));
}

TEST(FuzzRegressions, CalibrationCorpus)
{
  expectBothOutcomes(replay("fuzz_calibration", [](const std::string& path) {
    return attempt<pcl_wgicp::SequenceError>(
        [&] { pcl_wgicp::loadKittiCalibration(path); });
  }));
}

TEST(FuzzRegressions, PlyCorpus)
{
  expectBothOutcomes(replay("fuzz_ply", [](const std::string& path) {
    return attempt<pcl_wgicp::SequenceError>([&] { pcl_wgicp::loadPly(path); });
  }));
}

TEST(FuzzRegressions, ModelCorpus)
{
  expectBothOutcomes(replay("fuzz_model", [](const std::string& path) {
    return attempt<pcl_wgicp::core::ModelError>(
        [&] { pcl_wgicp::core::loadModel(path); });
  }));
}

// ---- the crashes the fuzzers found, each as its smallest form
// --------------------------------

/** A file in the temp folder holding `text`, removed at the end of the test. */
class TempFile
{
public:
  TempFile(const std::string& name, const std::string& text)
      : path_(fs::temp_directory_path()
              / ("pcl_wgicp_fuzzreg_" + std::to_string(::getpid()) + "_" + name))
  {
    std::ofstream(path_, std::ios::binary) << text;
  }
  ~TempFile()
  {
    fs::remove(path_);
  }
  std::string path() const
  {
    return path_.string();
  }

private:
  fs::path path_;
};

std::string
sequenceErrorOf(const std::function<void()>& read)
{
  try {
    read();
  } catch (const pcl_wgicp::SequenceError& e) {
    return e.what();
  }
  return "";
}

// PCL's header parser crashed (SEGV, or a 100 TB allocation) on a VIEWPOINT that is not
// seven numbers; PCL now decodes under a canonical header, so the file loads as its
// checked header says.
TEST(FuzzRegressions, PcdMalformedViewpointLoads)
{
  std::string text
      = "# .PCD v0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\n"
        "COUNT 1 1 1 1\nWIDTH 2\nHEIGHT 2\nVIEWPOINT 6 ' 0 1 0 0 0\nPOINTS 4\n"
        "DATA binary\n";
  for (int i = 0; i < 16; ++i) {
    const float v = 0.5f * i;
    text.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  const TempFile file("viewpoint.pcd", text);
  const auto cloud = pcl_wgicp::loadPcd(file.path());
  ASSERT_EQ(cloud->size(), 4u);
  EXPECT_EQ(cloud->width, 2u);
  EXPECT_FLOAT_EQ((*cloud)[3].z, 7.0f);
  EXPECT_FLOAT_EQ((*cloud)[3].intensity, 7.5f);
}

TEST(FuzzRegressions, PcdHugeWidthIsRejected)
{
  const TempFile file("huge.pcd",
                      "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 4294967296\n"
                      "HEIGHT 4294967296\nPOINTS 0\nDATA binary\n");
  const std::string error = sequenceErrorOf([&] { pcl_wgicp::loadPcd(file.path()); });
  // Refused before any allocation, naming the file and the size fields at fault.
  EXPECT_EQ(error.find(file.path()), 0u) << error;
  EXPECT_NE(error.find("WIDTH"), std::string::npos) << error;
}

// fromPCLPointCloud2 indexed an empty cloud (UB) for a PLY of zero vertices.
TEST(FuzzRegressions, PlyWithoutVerticesIsAnEmptyCloud)
{
  const TempFile file("empty.ply",
                      "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\n"
                      "property float y\nproperty float z\nend_header\n");
  EXPECT_EQ(pcl_wgicp::loadPly(file.path())->size(), 0u);
}

// PCL's PLY parser aborts on an assert for a list property on the vertex element.
TEST(FuzzRegressions, PlyVertexListPropertyIsRejected)
{
  const TempFile file("list.ply",
                      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                      "property float y\nproperty float z\n"
                      "property list uchar int vertex_indices\nend_header\n"
                      "0 0 0 1 5\n");
  const std::string error = sequenceErrorOf([&] { pcl_wgicp::loadPly(file.path()); });
  EXPECT_NE(error.find("list property 'vertex_indices' on the vertex element"),
            std::string::npos)
      << error;
}

// ... and on an assert for a header line with white space before "obj_info".
TEST(FuzzRegressions, PlyIndentedHeaderLineIsRejected)
{
  const TempFile file("indent.ply",
                      "ply\nformat ascii 1.0\n obj_info x\nelement vertex 1\n"
                      "property float x\nproperty float y\nproperty float z\n"
                      "end_header\n1 2 3\n");
  const std::string error = sequenceErrorOf([&] { pcl_wgicp::loadPly(file.path()); });
  EXPECT_NE(error.find("line 3"), std::string::npos) << error;
  EXPECT_NE(error.find("white space before the keyword"), std::string::npos) << error;
}

// A header claiming more vertices than the file holds (PCL allocates what the header
// says).
TEST(FuzzRegressions, PlyVertexCountBeyondTheFileIsRejected)
{
  const TempFile file("count.ply",
                      "ply\nformat binary_little_endian 1.0\n"
                      "element vertex 4000000000\nproperty float x\n"
                      "property float y\nproperty float z\nend_header\n");
  const std::string error = sequenceErrorOf([&] { pcl_wgicp::loadPly(file.path()); });
  EXPECT_NE(error.find("claims 4000000000 vertices"), std::string::npos) << error;
}

// A model whose values are finite in double but not in float loaded, then threw
// std::invalid_argument when a float network was built from it.
TEST(FuzzRegressions, ModelValuesMustFitFloat)
{
  for (const auto& file : inputsOf("fuzz_model")) {
    if (file.parent_path().filename() != "fuzz_model"
        || file.parent_path().parent_path().filename() != "regressions")
      continue;
    std::ifstream in(file, std::ios::binary);
    std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                    std::istreambuf_iterator<char>());
    // The payload parser behind the checksum is what the fuzzer reached: reseal it.
    std::vector<std::uint8_t> sealed = bytes;
    ASSERT_GE(sealed.size(), pcl_wgicp::core::kModelHeaderSize);
    const std::uint64_t payload = sealed.size() - pcl_wgicp::core::kModelHeaderSize;
    const std::uint64_t sum = pcl_wgicp::core::fnv1a64(
        sealed.data() + pcl_wgicp::core::kModelHeaderSize, payload);
    for (int i = 0; i < 8; ++i) {
      sealed[16 + i] = static_cast<std::uint8_t>(payload >> (8 * i));
      sealed[24 + i] = static_cast<std::uint8_t>(sum >> (8 * i));
    }
    for (const std::vector<std::uint8_t>* input : { &bytes, &sealed }) {
      try {
        const pcl_wgicp::core::Model model
            = pcl_wgicp::core::readModelFromBuffer(*input);
        EXPECT_NO_THROW(pcl_wgicp::core::makeNetwork<float>(model)) << file;
      } catch (const pcl_wgicp::core::ModelError& e) {
        EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);
      }
    }
  }
  // The smallest form: a tiny standard deviation.
  pcl_wgicp::core::Model model;
  model.architecture.input_dim = 1;
  model.architecture.point_layers = { 1 };
  model.architecture.head_layers = { 1 };
  model.feature_names = { "a" };
  model.feature_mean = Eigen::VectorXd::Zero(1);
  model.feature_std = Eigen::VectorXd::Constant(1, 1e-300);
  model.parameters = Eigen::VectorXd::Zero(model.architecture.numParameters());
  try {
    pcl_wgicp::core::validateModel(model, "tiny-std");
    ADD_FAILURE() << "a std of 1e-300 was accepted";
  } catch (const pcl_wgicp::core::ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("std of feature 'a'"), std::string::npos)
        << e.what();
  }
  model.feature_std(0) = 1.0;
  model.parameters(0) = 1e300;
  EXPECT_THROW(pcl_wgicp::core::validateModel(model, "huge-weight"),
               pcl_wgicp::core::ModelError);
}

} // namespace

} // namespace test_fuzz_regressions
