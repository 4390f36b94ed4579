#include <pcl_wgicp/common/atomic_file.h>

#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace pcl_wgicp
{
namespace common
{

namespace
{

void
removeQuietly(const std::string& tmp)
{
  std::error_code ignored;
  std::filesystem::remove(tmp, ignored);
}

} // namespace

void
moveIntoPlace(const std::string& tmp, const std::string& path)
{
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    removeQuietly(tmp);
    throw FileWriteError(
        path, "cannot move the written file into place (" + ec.message() + ")");
  }
}

std::string
temporarySibling(const std::string& path)
{
  static std::atomic<unsigned long> counter{ 0 };
  return path + ".tmp-" + std::to_string(static_cast<long>(::getpid())) + "-"
         + std::to_string(counter.fetch_add(1, std::memory_order_relaxed));
}

void
writeFileAtomically(const std::string& path,
                    const std::function<bool(const std::string&)>& write)
{
  const std::string tmp = temporarySibling(path);
  bool ok = false;
  try {
    ok = write(tmp);
  } catch (...) {
    removeQuietly(tmp);
    throw;
  }
  if (!ok) {
    removeQuietly(tmp);
    throw FileWriteError(path, "cannot write the file");
  }
  moveIntoPlace(tmp, path);
}

struct AtomicOutputFile::Impl {
  std::string path;
  std::string tmp;
  std::ofstream out;
  bool committed = false;
};

AtomicOutputFile::AtomicOutputFile(const std::string& path, bool binary)
    : impl_(new Impl)
{
  impl_->path = path;
  impl_->tmp = temporarySibling(path);
  impl_->out.open(impl_->tmp,
                  binary ? std::ios::binary | std::ios::trunc | std::ios::out
                         : std::ios::trunc | std::ios::out);
  if (!impl_->out)
    throw FileWriteError(
        path, std::string("cannot create the file (") + std::strerror(errno) + ")");
}

AtomicOutputFile::~AtomicOutputFile()
{
  if (impl_->committed)
    return;
  impl_->out.close();
  removeQuietly(impl_->tmp);
}

std::ostream&
AtomicOutputFile::stream()
{
  return impl_->out;
}

void
AtomicOutputFile::commit()
{
  if (impl_->committed)
    return;
  impl_->out.flush();
  impl_->out.close();
  if (!impl_->out) {
    removeQuietly(impl_->tmp);
    impl_->committed = true; // nothing left to clean up
    throw FileWriteError(impl_->path, "write error");
  }
  impl_->committed = true;
  moveIntoPlace(impl_->tmp, impl_->path);
}

const std::string&
AtomicOutputFile::path() const
{
  return impl_->path;
}

} // namespace common
} // namespace pcl_wgicp
