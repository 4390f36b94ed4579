// Private to the io readers: the PLY header grammar checked before PCL parses a file.
#pragma once

#include <string>

namespace pcl_wgicp
{
namespace io
{
namespace detail
{

/** PCL 1.13's PLY parser asserts (aborting the process) on a list property of the
 * vertex element and on a header line with white space before its keyword, and
 * allocates whatever vertex count the header claims: accept only the PLY header
 * grammar, no vertex list property and a vertex count the file can hold. SequenceError
 * otherwise. */
void checkPlyHeader(const std::string& path, const std::string& text);

} // namespace detail
} // namespace io
} // namespace pcl_wgicp
