// Strict numeric flags for the example programs. pcl::console::parse_argument reads
// a value that is not a number as 0 without an error (`-voxel abc` meant `-voxel 0`);
// cli::parseArgument refuses it with one line and exit code 1, and otherwise behaves
// like it (the index of the value, or -1 when the flag is absent).
#pragma once

#include <pcl/console/parse.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <type_traits>

namespace cli
{

[[noreturn]] inline void
badValue(char** argv, const char* name, const std::string& why)
{
  std::string program = argv[0];
  const std::size_t slash = program.find_last_of('/');
  if (slash != std::string::npos)
    program = program.substr(slash + 1);
  std::fflush(stdout); // the error stays the last line
  std::fprintf(stderr, "%s: %s %s\n", program.c_str(), name, why.c_str());
  std::exit(1);
}

inline int
parseArgument(int argc, char** argv, const char* name, std::string& value)
{
  return pcl::console::parse_argument(argc, argv, name, value);
}

template <typename T>
int
parseArgument(int argc, char** argv, const char* name, T& value)
{
  static_assert(std::is_arithmetic<T>::value, "a number or a std::string");
  const int index = pcl::console::find_argument(argc, argv, name);
  if (index < 0)
    return -1;
  if (index + 1 >= argc)
    badValue(argv, name, "needs a value");
  const std::string text = argv[index + 1];
  const char* begin = text.c_str();
  char* end = nullptr;
  errno = 0;
  if (std::is_floating_point<T>::value) {
    const double v = std::strtod(begin, &end);
    if (end == begin || *end != '\0' || errno == ERANGE)
      badValue(argv, name, "'" + text + "' is not a number");
    value = static_cast<T>(v);
  } else if (std::is_signed<T>::value) {
    const long long v = std::strtoll(begin, &end, 10);
    if (end == begin || *end != '\0' || errno == ERANGE
        || v < static_cast<long long>(std::numeric_limits<T>::min())
        || v > static_cast<long long>(std::numeric_limits<T>::max()))
      badValue(argv, name, "'" + text + "' is not a whole number in range");
    value = static_cast<T>(v);
  } else {
    const unsigned long long v = std::strtoull(begin, &end, 10);
    if (end == begin || *end != '\0' || errno == ERANGE
        || text.find('-') != std::string::npos
        || v > static_cast<unsigned long long>(std::numeric_limits<T>::max()))
      badValue(
          argv, name, "'" + text + "' is not a non-negative whole number in range");
    value = static_cast<T>(v);
  }
  return index + 1;
}

} // namespace cli
