#include "text_file.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

namespace pcl_wgicp
{
namespace io
{
namespace detail
{

[[noreturn]] void
fail(const std::string& path, const std::string& what)
{
  throw SequenceError(path + ": " + what);
}

std::string
readWholeFile(const std::string& path)
{
  std::ifstream in(path, std::ios::binary);
  if (!in)
    fail(path, std::string("cannot open for reading (") + std::strerror(errno) + ")");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad())
    fail(path, "read error");
  return buffer.str();
}

std::vector<std::string>
splitWords(const std::string& line)
{
  std::vector<std::string> words;
  std::istringstream stream(line);
  for (std::string word; stream >> word;)
    words.push_back(word);
  return words;
}

/** Parse one decimal number that must fill the whole word; NaN/inf parse (callers
 * decide). */
bool
parseNumber(const std::string& word, double& value)
{
  const char* begin = word.c_str();
  char* end = nullptr;
  errno = 0;
  value = std::strtod(begin, &end);
  return end != begin && *end == '\0' && errno != ERANGE;
}

/** Lines of a text file with their 1-based numbers; a final line without '\n' counts.
 */
std::vector<std::string>
splitLines(const std::string& text)
{
  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string::npos)
      end = text.size();
    std::string line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r')
      line.pop_back();
    lines.push_back(line);
    start = end + 1;
  }
  return lines;
}

/** Read `count` finite numbers from the words of one line into out (row-major). */
void
parseFiniteNumbers(const std::string& path,
                   std::size_t line_number,
                   const std::vector<std::string>& words,
                   std::size_t first_word,
                   std::size_t count,
                   double* out)
{
  if (words.size() - first_word != count)
    fail(path,
         "line " + std::to_string(line_number) + ": expected " + std::to_string(count)
             + " numbers, found " + std::to_string(words.size() - first_word));
  for (std::size_t k = 0; k < count; ++k) {
    const std::string& word = words[first_word + k];
    if (!parseNumber(word, out[k]))
      fail(path,
           "line " + std::to_string(line_number) + ": value " + std::to_string(k + 1)
               + " '" + word + "' is not a number");
    if (!std::isfinite(out[k]))
      fail(path,
           "line " + std::to_string(line_number) + ": value " + std::to_string(k + 1)
               + " '" + word + "' is not finite");
  }
}

Eigen::Matrix4d
matrixFromRowMajor3x4(const double* v)
{
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c)
      m(r, c) = v[4 * r + c];
  return m;
}

} // namespace detail
} // namespace io
} // namespace pcl_wgicp
