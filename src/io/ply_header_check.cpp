// The PLY header check that runs before PCL's PLY parser sees a file (see
// ply_header_check.h).
#include "ply_header_check.h"

#include "text_file.h"

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <vector>

namespace pcl_wgicp
{
namespace io
{
namespace detail
{
namespace
{

/** A decimal count that fills the whole word and fits 64 bits. */
bool
parseCount(const std::string& word, std::uint64_t& value)
{
  if (word.empty() || word.find_first_not_of("0123456789") != std::string::npos)
    return false;
  errno = 0;
  value = std::strtoull(word.c_str(), nullptr, 10);
  return errno != ERANGE;
}

/** Bytes of a PLY scalar type, 0 for an unknown type name. */
std::uint64_t
plyTypeSize(const std::string& type)
{
  for (const char* t : { "char", "int8", "uchar", "uint8" })
    if (type == t)
      return 1;
  for (const char* t : { "short", "int16", "ushort", "uint16" })
    if (type == t)
      return 2;
  for (const char* t : { "int", "int32", "uint", "uint32", "float", "float32" })
    if (type == t)
      return 4;
  return type == "double" || type == "float64" ? 8 : 0;
}

} // namespace

/** PCL's PLY parser aborts on an assert for a list property on the vertex element,
 * skips lines it does not know, and allocates whatever vertex count the header claims:
 * accept only the header lines of the PLY format, no vertex list property, and a vertex
 * count the rest of the file can hold, before PCL sees the file. */
void
checkPlyHeader(const std::string& path, const std::string& text)
{
  std::size_t offset = 0, line_number = 0, vertex_properties = 0;
  std::string element, format;
  bool has_vertex = false;
  std::uint64_t vertices = 0, vertex_bytes = 0;
  for (;;) {
    if (offset >= text.size())
      fail(path, "PLY header has no end_header line");
    std::size_t end = text.find('\n', offset);
    if (end == std::string::npos)
      end = text.size();
    std::string line = text.substr(offset, end - offset);
    if (!line.empty() && line.back() == '\r')
      line.pop_back();
    offset = end + 1;
    const std::string where = "PLY header line " + std::to_string(++line_number) + ": ";
    const std::vector<std::string> words = splitWords(line);
    if (line_number == 1) {
      if (words.size() != 1 || words[0] != "ply")
        fail(path, where + "no 'ply' magic (not a PLY file)");
      continue;
    }
    // PCL asserts that a line starts with its keyword (" obj_info" aborts it).
    if (words.empty() || line.compare(0, words[0].size(), words[0]) != 0)
      fail(path, where + "empty line or white space before the keyword");
    for (const char c : line)
      if (static_cast<unsigned char>(c) < 0x20 && c != '\t')
        fail(path, where + "control character in the header");
    const std::string& key = words[0];
    if (key == "comment" || key == "obj_info")
      continue;
    if (key == "end_header")
      break;
    std::uint64_t count = 0;
    if (key == "format" && format.empty() && words.size() == 3
        && (words[1] == "ascii" || words[1] == "binary_little_endian"
            || words[1] == "binary_big_endian"))
      format = words[1];
    else if (key == "element" && words.size() == 3 && parseCount(words[2], count)) {
      element = words[1];
      if (element == "vertex") {
        if (has_vertex)
          fail(path, where + "a second vertex element");
        has_vertex = true;
        vertices = count;
      }
    } else if (key == "property" && !element.empty() && words.size() == 3
               && plyTypeSize(words[1]) > 0) {
      if (element == "vertex") {
        vertex_bytes += plyTypeSize(words[1]);
        ++vertex_properties;
      }
    } else if (key == "property" && !element.empty() && words.size() == 5
               && words[1] == "list" && plyTypeSize(words[2]) > 0
               && plyTypeSize(words[3]) > 0) {
      if (element == "vertex")
        fail(path, where + "list property '" + words[4] + "' on the vertex element");
    } else
      fail(path,
           where + "malformed or unknown header line '" + line.substr(0, 40) + "'");
  }
  if (format.empty())
    fail(path, "PLY header has no valid format line");
  // Every vertex needs vertex_bytes in binary, two characters a value in ascii.
  const std::uint64_t body = offset < text.size() ? text.size() - offset : 0;
  const std::uint64_t per_vertex
      = format == "ascii" ? 2 * vertex_properties : vertex_bytes;
  if (vertices > 0 && (per_vertex == 0 || vertices > body / per_vertex))
    fail(path,
         "PLY header claims " + std::to_string(vertices) + " vertices, the "
             + std::to_string(body) + " bytes after the header cannot hold them");
}

} // namespace detail
} // namespace io
} // namespace pcl_wgicp
