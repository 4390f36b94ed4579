#include <pcl_wgicp/core/model_io.h>
#include <pcl_wgicp/model_path.h>

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>

#ifndef PCL_WGICP_MODEL_INSTALL_DIR
#error "PCL_WGICP_MODEL_INSTALL_DIR must be defined by the build"
#endif
#ifndef PCL_WGICP_LIB_TO_MODEL_DIR
#error "PCL_WGICP_LIB_TO_MODEL_DIR must be defined by the build"
#endif
#ifndef PCL_WGICP_MODEL_SOURCE_DIR
#error "PCL_WGICP_MODEL_SOURCE_DIR must be defined by the build"
#endif

namespace pcl_wgicp
{

std::vector<std::string>
modelSearchDirectories()
{
  std::vector<std::string> dirs;
  if (const char* env = std::getenv("PCL_WGICP_MODEL_DIR"))
    if (*env)
      dirs.emplace_back(env);
  // A relocated install (another prefix, an extracted package): the models next to this
  // library.
  namespace fs = std::filesystem;
  Dl_info info;
  if (::dladdr(reinterpret_cast<void*>(&modelSearchDirectories), &info)
      && info.dli_fname) {
    std::error_code ec;
    const fs::path here
        = fs::path(info.dli_fname).parent_path() / PCL_WGICP_LIB_TO_MODEL_DIR;
    if (fs::is_directory(here, ec)
        && !fs::equivalent(here, fs::path(PCL_WGICP_MODEL_INSTALL_DIR), ec))
      dirs.emplace_back(fs::weakly_canonical(here, ec).string());
  }
  dirs.emplace_back(PCL_WGICP_MODEL_INSTALL_DIR);
  dirs.emplace_back(PCL_WGICP_MODEL_SOURCE_DIR);
  return dirs;
}

std::string
resolveModelPath(const std::string& model)
{
  namespace fs = std::filesystem;
  const std::string name = model.empty() ? kDefaultModelFileName : model;
  std::error_code ec;
  if (!model.empty() && fs::is_regular_file(model, ec))
    return model;
  const bool bare = fs::path(name).filename() == fs::path(name);
  std::string looked;
  if (!model.empty())
    looked = "'" + model + "'";
  if (bare) {
    for (const std::string& dir : modelSearchDirectories()) {
      const fs::path candidate = fs::path(dir) / name;
      if (fs::is_regular_file(candidate, ec))
        return candidate.string();
      looked += (looked.empty() ? "" : ", ") + ("'" + candidate.string() + "'");
    }
  }
  throw core::ModelError(
      name,
      "model file not found; looked for " + looked
          + " (pass a path, or set PCL_WGICP_MODEL_DIR to the folder "
            "holding "
          + name + ")");
}

} // namespace pcl_wgicp
