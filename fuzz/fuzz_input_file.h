/*
 * Fuzz-target helper: the readers take file paths, so each input is written to a file
 * in memory (/dev/shm when present, else the temp folder), named per process so that
 * parallel fuzzing jobs do not share it.
 */
#pragma once

#include <pcl/console/print.h>

#include <fcntl.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace pcl_wgicp_fuzz
{

/** \brief A per-process scratch file that holds the current fuzz input. */
class InputFile
{
public:
  /** \param[in] extension file-name extension, with the dot (".pcd") */
  explicit InputFile(const std::string& extension)
  {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    const std::filesystem::path dir = std::filesystem::is_directory("/dev/shm")
                                          ? std::filesystem::path("/dev/shm")
                                          : std::filesystem::temp_directory_path();
    path_
        = (dir / ("pcl_wgicp_fuzz_" + std::to_string(::getpid()) + extension)).string();
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0600);
    if (fd_ < 0)
      std::abort();
  }

  ~InputFile()
  {
    ::close(fd_);
    std::remove(path_.c_str());
  }

  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  /** \brief Replace the file's content by the input (the file stays open: no open/close
   * a run); aborts if the file cannot be written. */
  const std::string& write(const std::uint8_t* data, std::size_t size)
  {
    if (::ftruncate(fd_, 0) != 0
        || (size > 0 && ::pwrite(fd_, data, size, 0) != static_cast<ssize_t>(size)))
      std::abort();
    return path_;
  }

  /** \brief The file's path. */
  const std::string& path() const
  {
    return path_;
  }

private:
  std::string path_;
  int fd_ = -1;
};

} // namespace pcl_wgicp_fuzz
