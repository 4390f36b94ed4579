/**
 * Where weight-network model files are found.
 *
 * A model named by the caller wins; else the folder in the environment variable
 * PCL_WGICP_MODEL_DIR; else share/pcl_wgicp/models beside the loaded library (a
 * moved install, an extracted package); else the install folder and the source
 * tree's models/ folder, so programs run from a build folder find them too.
 */
#pragma once

#include <string>
#include <vector>

namespace pcl_wgicp
{

/** \brief File name of the default (shipped) weight model. */
constexpr const char* kDefaultModelFileName = "wgicp_default.wgnn";

/** \brief The folders searched for a model name, in order: $PCL_WGICP_MODEL_DIR
 * (set, not empty), the library's own (if not the install folder), the install folder,
 * models/. */
std::vector<std::string> modelSearchDirectories();

/** \brief The path of a model file.
 * \param[in] model a path to an existing file (used as is), or a bare file name
 *            looked up in modelSearchDirectories(); empty (default) means
 *            kDefaultModelFileName
 * \return an existing file's path
 * \throws core::ModelError naming every place looked at when nothing is found
 */
std::string resolveModelPath(const std::string& model = "");

} // namespace pcl_wgicp
