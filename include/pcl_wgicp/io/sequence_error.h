/*
 * pcl_wgicp — the one exception type of the sequence readers and writers.
 */
#pragma once

#include <stdexcept>

namespace pcl_wgicp
{
namespace io
{

/** \brief Thrown for unreadable or malformed sequence files. what() is one line that
 * names the file and, where it applies, the line number or byte offset of the problem.
 */
class SequenceError : public std::runtime_error
{
public:
  using std::runtime_error::runtime_error;
};

} // namespace io
} // namespace pcl_wgicp
