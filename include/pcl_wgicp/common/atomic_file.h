/**
 * Output files that are never half-written: every writer of the library and its
 * programs writes the complete file under a temporary name in the same folder and
 * renames it onto the final name (rename is atomic within one file system). A program
 * killed while writing leaves the previous file (or none) under the final name, plus at
 * most a stale temporary `<name>.tmp-<pid>-<n>` beside it.
 */
#pragma once

#include <functional>
#include <memory>
#include <ostream>
#include <stdexcept>
#include <string>
#include <type_traits>

namespace pcl_wgicp
{
namespace common
{

/** \brief Thrown when a file cannot be written or moved into place. what() is one
 * line naming the file and the reason. */
class FileWriteError : public std::runtime_error
{
public:
  FileWriteError(const std::string& path, const std::string& reason)
      : std::runtime_error(path + ": " + reason), reason_(reason)
  {
  }

  /** \brief What went wrong, without the file name. */
  const std::string& reason() const
  {
    return reason_;
  }

private:
  std::string reason_;
};

/** \brief The temporary sibling a file is written under before the rename:
 * `path + ".tmp-<process id>-<counter>"`, unique per process and call. */
std::string temporarySibling(const std::string& path);

/** \brief Rename the finished temporary `tmp` onto `path` (atomic within one file
 * system). On failure the temporary is removed and `path` stays as it was.
 * \throws FileWriteError */
void moveIntoPlace(const std::string& tmp, const std::string& path);

/** \brief Write `path` through a temporary sibling. `write` receives the temporary
 * path and must write the whole file there; it reports failure by returning false or
 * by throwing. On success the file is renamed onto `path`; on failure the temporary is
 * removed, the file under `path` stays as it was and FileWriteError is thrown (an
 * exception thrown by `write` is passed on unchanged after the clean-up).
 * \throws FileWriteError */
void writeFileAtomically(const std::string& path,
                         const std::function<bool(const std::string&)>& write);

/** \brief A stream onto a temporary sibling of `path` that becomes `path` on commit().
 * Destroyed without commit() (an exception, an early return), it removes the
 * temporary and leaves `path` untouched. */
class AtomicOutputFile
{
public:
  /** \param[in] path the final name
   * \param[in] binary open in binary mode
   * \throws FileWriteError when the temporary cannot be created */
  explicit AtomicOutputFile(const std::string& path, bool binary = false);
  ~AtomicOutputFile();
  AtomicOutputFile(const AtomicOutputFile&) = delete;
  AtomicOutputFile& operator=(const AtomicOutputFile&) = delete;

  /** \brief The stream to write the file's contents to. */
  std::ostream& stream();

  /** \brief Flush, close and rename onto the final name.
   * \throws FileWriteError when a write failed or the rename does */
  void commit();

  /** \brief The final name. */
  const std::string& path() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/** \brief Write `path` through an AtomicOutputFile: body(std::ostream&) writes the
 * contents, then the file is committed. A FileWriteError is rethrown as
 * Error(what()), so a module keeps its one exception type; anything body throws
 * passes unchanged and leaves `path` untouched. */
template <typename Error = FileWriteError, typename Body>
void
writeStreamAtomically(const std::string& path, Body&& body, bool binary = false)
{
  try {
    AtomicOutputFile file(path, binary);
    body(file.stream());
    file.commit();
  } catch (const FileWriteError& e) {
    if constexpr (std::is_same_v<Error, FileWriteError>)
      throw;
    else
      throw Error(e.what());
  }
}

} // namespace common
} // namespace pcl_wgicp
