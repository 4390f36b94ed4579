// Private to the io readers: whole-file reading, words and lines, strict numbers.
#pragma once

#include <pcl_wgicp/io/sequence_error.h>

#include <Eigen/Core>

#include <cstddef>
#include <string>
#include <vector>

namespace pcl_wgicp
{
namespace io
{
namespace detail
{

/** Throw SequenceError("path: what"). */
[[noreturn]] void fail(const std::string& path, const std::string& what);

/** The file's bytes; SequenceError when it cannot be opened or read. */
std::string readWholeFile(const std::string& path);

/** Whitespace-separated words of one line. */
std::vector<std::string> splitWords(const std::string& line);

/** Parse one decimal number that must fill the whole word; NaN/inf parse (callers
 * decide). */
bool parseNumber(const std::string& word, double& value);

/** Lines of a text file ("\r\n" or "\n"); a final line without '\n' counts. */
std::vector<std::string> splitLines(const std::string& text);

/** Read `count` finite numbers from words[first_word...] of line line_number into out;
 * SequenceError naming the file, line and value otherwise. */
void parseFiniteNumbers(const std::string& path,
                        std::size_t line_number,
                        const std::vector<std::string>& words,
                        std::size_t first_word,
                        std::size_t count,
                        double* out);

/** The 4×4 transform whose top 3×4 is v, row-major. */
Eigen::Matrix4d matrixFromRowMajor3x4(const double* v);

} // namespace detail
} // namespace io
} // namespace pcl_wgicp
