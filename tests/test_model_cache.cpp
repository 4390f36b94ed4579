// Model cache: one validated copy per unchanged file, a re-read when the file
// changes, one copy under concurrent first loads, and no caching of bad files.
#include <pcl_wgicp/core/model_cache.h>
#include <pcl_wgicp/core/point_features.h>

#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

// This file's own namespace: the unity build compiles several test files together.
namespace test_model_cache
{

using namespace pcl_wgicp::core;
namespace fs = std::filesystem;

namespace
{

Model
modelWithSeed(std::uint32_t seed)
{
  WeightNetwork<double> net;
  net.initialize(seed);
  return makeModel(net, pointFeatureNames(false), "seed " + std::to_string(seed));
}

class ModelCache : public ::testing::Test
{
protected:
  void SetUp() override
  {
    clearModelCache();
    dir_ = fs::temp_directory_path()
           / ("pcl_wgicp_model_cache_" + std::to_string(::getpid()) + "_"
              + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = (dir_ / "model.wgnn").string();
  }

  void TearDown() override
  {
    clearModelCache();
    fs::remove_all(dir_);
  }

  /** Move the file's modification time by seconds (a rewrite within one clock tick
   * must still be seen; the test makes the change explicit). */
  void touch(int seconds)
  {
    fs::last_write_time(path_,
                        fs::last_write_time(path_) + std::chrono::seconds(seconds));
  }

  fs::path dir_;
  std::string path_;
};

} // namespace

TEST_F(ModelCache, SameFileGivesSamePointer)
{
  saveModel(modelWithSeed(3), path_);
  const auto a = loadModelCached(path_);
  const auto b = loadModelCached(path_);
  ASSERT_TRUE(a);
  EXPECT_EQ(a.get(), b.get());
  EXPECT_EQ(a->description, "seed 3");
  EXPECT_EQ(modelCacheSize(), 1u);
  // The same file by another spelling of its path is the same entry.
  const auto c = loadModelCached((dir_ / "." / "model.wgnn").string());
  EXPECT_EQ(a.get(), c.get());
  fs::create_symlink(path_, dir_ / "link.wgnn");
  const auto d = loadModelCached((dir_ / "link.wgnn").string());
  EXPECT_EQ(a.get(), d.get());
  EXPECT_EQ(modelCacheSize(), 1u);
}

TEST_F(ModelCache, ChangedFileIsReadAgain)
{
  saveModel(modelWithSeed(3), path_);
  const auto first = loadModelCached(path_);
  saveModel(modelWithSeed(4),
            path_); // new contents (and a new inode: rename into place)
  touch(5);
  const auto second = loadModelCached(path_);
  EXPECT_NE(first.get(), second.get());
  EXPECT_EQ(second->description, "seed 4");
  EXPECT_EQ(second->parameters, loadModel(path_).parameters);
  // The old copy stays valid for whoever holds it.
  EXPECT_EQ(first->description, "seed 3");
  EXPECT_EQ(loadModelCached(path_).get(), second.get());
}

TEST_F(ModelCache, InPlaceRewriteWithNewMtimeIsReadAgain)
{
  saveModel(modelWithSeed(3), path_);
  const auto first = loadModelCached(path_);
  // Overwrite in place: same inode, same size, only the contents and mtime change.
  const std::vector<std::uint8_t> bytes = writeModelToBuffer(modelWithSeed(8));
  ASSERT_EQ(bytes.size(), fs::file_size(path_));
  {
    std::fstream out(path_, std::ios::binary | std::ios::in | std::ios::out);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  }
  touch(7);
  const auto second = loadModelCached(path_);
  EXPECT_NE(first.get(), second.get());
  EXPECT_EQ(second->description, "seed 8");
}

TEST_F(ModelCache, ConcurrentLoadsShareOneCopy)
{
  saveModel(modelWithSeed(3), path_);
  constexpr int kThreads = 8;
  std::vector<std::shared_ptr<const Model>> got(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] { got[t] = loadModelCached(path_); });
  for (auto& t : threads)
    t.join();
  for (int t = 0; t < kThreads; ++t) {
    ASSERT_TRUE(got[t]);
    EXPECT_EQ(got[t].get(), got[0].get()) << "thread " << t;
  }
  EXPECT_EQ(modelCacheSize(), 1u);
}

TEST_F(ModelCache, CorruptFileIsAnErrorAndNotCached)
{
  {
    std::ofstream out(path_, std::ios::binary);
    out << "WGICPNET but not a model";
  }
  EXPECT_THROW(loadModelCached(path_), ModelError);
  EXPECT_EQ(modelCacheSize(), 0u);
  try {
    loadModelCached(path_);
    FAIL() << "no exception";
  } catch (const ModelError& e) {
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("model.wgnn"), std::string::npos) << e.what();
  }
  // Fixed on disk: now it loads.
  saveModel(modelWithSeed(3), path_);
  touch(3);
  EXPECT_EQ(loadModelCached(path_)->description, "seed 3");
  // Corrupted again after being cached: an error, not the stale copy.
  {
    std::ofstream out(path_, std::ios::binary | std::ios::trunc);
    out << "garbage";
  }
  touch(6);
  EXPECT_THROW(loadModelCached(path_), ModelError);
  EXPECT_EQ(modelCacheSize(), 0u);
}

TEST_F(ModelCache, MissingFileIsAnError)
{
  EXPECT_THROW(loadModelCached((dir_ / "absent.wgnn").string()), ModelError);
  EXPECT_EQ(modelCacheSize(), 0u);
}

} // namespace test_model_cache
