// Model path resolution: argument > $PCL_WGICP_MODEL_DIR > compiled-in folders.
#include <pcl_wgicp/core/model_io.h>
#include <pcl_wgicp/model_path.h>

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <unistd.h>

// This file's own namespace: the unity build compiles several test files together.
namespace test_model_path
{

namespace fs = std::filesystem;

namespace
{

struct TempDir {
  TempDir()
      : path(fs::temp_directory_path()
             / ("pcl_wgicp_model_path_" + std::to_string(::getpid())))
  {
    fs::create_directories(path);
  }
  ~TempDir()
  {
    fs::remove_all(path);
  }
  std::string touch(const std::string& name) const
  {
    std::ofstream(path / name) << "x";
    return (path / name).string();
  }
  fs::path path;
};

} // namespace

TEST(ModelPath, ArgumentEnvironmentAndDefaults)
{
  TempDir dir;
  const std::string explicit_file = dir.touch("mine.wgnn");
  ::unsetenv("PCL_WGICP_MODEL_DIR");
  // The compiled-in folders are always searched, install folder first.
  const auto defaults = pcl_wgicp::modelSearchDirectories();
  ASSERT_EQ(defaults.size(), 2u);
  EXPECT_EQ(fs::path(defaults[0]).filename(),
            "models"); // <prefix>/share/pcl_wgicp/models
  EXPECT_EQ(fs::path(defaults[1]).filename(), "models"); // the source tree's models/

  // An existing path is used as is.
  EXPECT_EQ(pcl_wgicp::resolveModelPath(explicit_file), explicit_file);

  // The environment folder comes first for bare names and the default name.
  ::setenv("PCL_WGICP_MODEL_DIR", dir.path.c_str(), 1);
  const auto with_env = pcl_wgicp::modelSearchDirectories();
  ASSERT_EQ(with_env.size(), 3u);
  EXPECT_EQ(with_env[0], dir.path.string());
  EXPECT_EQ(with_env[1], defaults[0]);
  EXPECT_EQ(with_env[2], defaults[1]);
  EXPECT_EQ(pcl_wgicp::resolveModelPath("mine.wgnn"), explicit_file);
  const std::string def = dir.touch(pcl_wgicp::kDefaultModelFileName);
  EXPECT_EQ(pcl_wgicp::resolveModelPath(), def);
  ::unsetenv("PCL_WGICP_MODEL_DIR");
}

TEST(ModelPath, NotFoundNamesEveryPlace)
{
  TempDir dir;
  ::setenv("PCL_WGICP_MODEL_DIR", dir.path.c_str(), 1);
  try {
    pcl_wgicp::resolveModelPath("absent.wgnn");
    ADD_FAILURE() << "found a model that does not exist";
  } catch (const pcl_wgicp::core::ModelError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("model file not found"), std::string::npos) << what;
    EXPECT_NE(what.find((dir.path / "absent.wgnn").string()), std::string::npos)
        << what;
    for (const auto& d : pcl_wgicp::modelSearchDirectories())
      EXPECT_NE(what.find(d), std::string::npos) << what;
    EXPECT_NE(what.find("PCL_WGICP_MODEL_DIR"), std::string::npos) << what;
  }
  // A path with folders that does not exist is not searched for elsewhere.
  EXPECT_THROW(pcl_wgicp::resolveModelPath("/no/such/dir/absent.wgnn"),
               pcl_wgicp::core::ModelError);
  ::unsetenv("PCL_WGICP_MODEL_DIR");
}

} // namespace test_model_path
