#include <pcl_wgicp/core/model_cache.h>

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <map>
#include <mutex>

namespace pcl_wgicp
{
namespace core
{

namespace
{

/** What tells one version of a file from another. */
struct FileIdentity {
  dev_t device = 0;
  ino_t inode = 0;
  off_t size = 0;
  std::int64_t mtime_ns = 0;

  bool operator==(const FileIdentity& o) const
  {
    return device == o.device && inode == o.inode && size == o.size
           && mtime_ns == o.mtime_ns;
  }
};

FileIdentity
identityOf(const std::string& path)
{
  struct stat s;
  if (::stat(path.c_str(), &s) != 0)
    throw ModelError(path,
                     std::string("cannot open for reading: ") + std::strerror(errno));
  FileIdentity id;
  id.device = s.st_dev;
  id.inode = s.st_ino;
  id.size = s.st_size;
  id.mtime_ns = static_cast<std::int64_t>(s.st_mtim.tv_sec) * 1000000000
                + static_cast<std::int64_t>(s.st_mtim.tv_nsec);
  return id;
}

/** One file's slot; its mutex makes concurrent first loads read the file once. */
struct Entry {
  std::mutex mutex;
  FileIdentity identity;
  std::shared_ptr<const Model> model;
};

std::mutex&
cacheMutex()
{
  static std::mutex m;
  return m;
}

std::map<std::string, std::shared_ptr<Entry>>&
cacheEntries()
{
  static std::map<std::string, std::shared_ptr<Entry>> entries;
  return entries;
}

std::string
resolvedPath(const std::string& path)
{
  std::error_code ec;
  const std::filesystem::path canonical = std::filesystem::canonical(path, ec);
  if (ec) // missing: loadModel() gives the error with the name as the caller wrote it
    return path;
  return canonical.string();
}

} // namespace

std::shared_ptr<const Model>
loadModelCached(const std::string& path)
{
  const std::string key = resolvedPath(path);
  std::shared_ptr<Entry> entry;
  {
    std::lock_guard<std::mutex> lock(cacheMutex());
    std::shared_ptr<Entry>& slot = cacheEntries()[key];
    if (!slot)
      slot = std::make_shared<Entry>();
    entry = slot;
  }
  std::lock_guard<std::mutex> lock(entry->mutex);
  const FileIdentity before = identityOf(key);
  if (entry->model && entry->identity == before)
    return entry->model;
  entry->model.reset();
  auto model = std::make_shared<const Model>(loadModel(key));
  // A file rewritten while it was read is returned but not kept.
  if (identityOf(key) == before) {
    entry->identity = before;
    entry->model = model;
  }
  return model;
}

void
clearModelCache()
{
  std::lock_guard<std::mutex> lock(cacheMutex());
  cacheEntries().clear();
}

std::size_t
modelCacheSize()
{
  std::lock_guard<std::mutex> lock(cacheMutex());
  std::size_t n = 0;
  for (const auto& kv : cacheEntries()) {
    std::lock_guard<std::mutex> entry_lock(kv.second->mutex);
    n += kv.second->model ? 1 : 0;
  }
  return n;
}

} // namespace core
} // namespace pcl_wgicp
