/*
 * pcl_wgicp — load each model file once per process.
 *
 * Reading and validating a model file takes tens of milliseconds; estimators built one
 * per cloud would pay that every time. loadModelCached() keeps one validated copy per
 * file and hands out shared pointers to it. The copy is keyed by the file's resolved
 * path and checked against its identity on disk (device, inode, size, modification
 * time) on every call, so a file rewritten or replaced on disk is read again.
 */
#pragma once

#include <pcl_wgicp/core/model_io.h>

#include <cstddef>
#include <memory>
#include <string>

namespace pcl_wgicp
{
namespace core
{

/** \brief The model in a file, read and validated once while the file is unchanged.
 *
 * Thread-safe: concurrent calls for the same file read it once and all get the same
 * copy. A file that fails to load is not cached (the next call tries again).
 * \param[in] path the model file (relative paths are resolved against the current
 *            folder; symbolic links are followed)
 * \return the shared, immutable model
 * \throws ModelError when the file cannot be read or is not a valid model
 */
std::shared_ptr<const Model> loadModelCached(const std::string& path);

/** \brief Forget every cached model (the next loadModelCached() reads the file). */
void clearModelCache();

/** \brief Number of model files currently cached. */
std::size_t modelCacheSize();

} // namespace core
} // namespace pcl_wgicp
