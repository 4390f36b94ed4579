#include <pcl_wgicp/io/sequence.h>

#include <pcl/PCLPointCloud2.h>
#include <pcl/common/io.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/conversions.h>

#include <Eigen/LU>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <cctype>
#include <limits>
#include <sstream>

namespace pcl_wgicp {
namespace {

namespace fs = std::filesystem;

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

/** Parse one decimal number that must fill the whole word; NaN/inf parse (callers decide). */
bool
parseNumber(const std::string& word, double& value)
{
  const char* begin = word.c_str();
  char* end = nullptr;
  errno = 0;
  value = std::strtod(begin, &end);
  return end != begin && *end == '\0' && errno != ERANGE;
}

bool
parseCount(const std::string& word, std::uint64_t& value)
{
  if (word.empty() || word.find_first_not_of("0123456789") != std::string::npos)
    return false;
  errno = 0;
  value = std::strtoull(word.c_str(), nullptr, 10);
  return errno != ERANGE;
}

/** Lines of a text file with their 1-based numbers; a final line without '\n' counts. */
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
    fail(path, "line " + std::to_string(line_number) + ": expected " + std::to_string(count) +
                   " numbers, found " + std::to_string(words.size() - first_word));
  for (std::size_t k = 0; k < count; ++k) {
    const std::string& word = words[first_word + k];
    if (!parseNumber(word, out[k]))
      fail(path, "line " + std::to_string(line_number) + ": value " + std::to_string(k + 1) +
                     " '" + word + "' is not a number");
    if (!std::isfinite(out[k]))
      fail(path, "line " + std::to_string(line_number) + ": value " + std::to_string(k + 1) +
                     " '" + word + "' is not finite");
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

// ---- PCD header validation -------------------------------------------------------------------

struct PcdHeader {
  std::vector<std::string> fields;
  std::vector<std::uint64_t> sizes;
  std::vector<char> types;
  std::vector<std::uint64_t> counts;
  std::uint64_t width = 0, height = 1, points = 0;
  bool has_points = false, has_width = false;
  std::string data;
  std::size_t data_offset = 0;  // byte offset of the first data byte
  std::size_t data_line = 0;    // line number of the DATA line
};

PcdHeader
parsePcdHeader(const std::string& path, const std::string& text)
{
  PcdHeader header;
  std::size_t offset = 0, line_number = 0;
  while (offset < text.size()) {
    std::size_t end = text.find('\n', offset);
    if (end == std::string::npos)
      end = text.size();
    std::string line = text.substr(offset, end - offset);
    offset = std::min(end + 1, text.size());
    ++line_number;
    const std::string where = "header line " + std::to_string(line_number) + ": ";
    const std::vector<std::string> words = splitWords(line);
    if (words.empty() || words[0][0] == '#')
      continue;
    const std::string& key = words[0];
    auto countList = [&](std::vector<std::uint64_t>& list) {
      for (std::size_t k = 1; k < words.size(); ++k) {
        std::uint64_t v = 0;
        if (!parseCount(words[k], v))
          fail(path, where + key + " value '" + words[k] + "' is not a non-negative integer");
        list.push_back(v);
      }
    };
    auto single = [&](std::uint64_t& value) {
      if (words.size() != 2 || !parseCount(words[1], value))
        fail(path, where + key + " needs one non-negative integer");
    };
    if (key == "VERSION" || key == "VIEWPOINT")
      continue;
    if (key == "FIELDS" || key == "COLUMNS")
      header.fields.assign(words.begin() + 1, words.end());
    else if (key == "SIZE")
      countList(header.sizes);
    else if (key == "TYPE") {
      for (std::size_t k = 1; k < words.size(); ++k) {
        if (words[k].size() != 1 || std::string("FIU").find(words[k][0]) == std::string::npos)
          fail(path, where + "TYPE '" + words[k] + "' is not F, I or U");
        header.types.push_back(words[k][0]);
      }
    }
    else if (key == "COUNT")
      countList(header.counts);
    else if (key == "WIDTH") {
      single(header.width);
      header.has_width = true;
    }
    else if (key == "HEIGHT")
      single(header.height);
    else if (key == "POINTS") {
      single(header.points);
      header.has_points = true;
    }
    else if (key == "DATA") {
      if (words.size() != 2 ||
          (words[1] != "ascii" && words[1] != "binary" && words[1] != "binary_compressed"))
        fail(path, where + "DATA must be ascii, binary or binary_compressed");
      header.data = words[1];
      header.data_offset = offset;
      header.data_line = line_number;
      break;
    }
    else
      fail(path, where + "unknown header keyword '" + key + "' (not a PCD file?)");
  }
  if (header.data.empty())
    fail(path, "no DATA line in the header (not a PCD file, or truncated header)");
  const std::size_t n = header.fields.size();
  if (n == 0)
    fail(path, "header has no FIELDS");
  if (header.counts.empty())
    header.counts.assign(n, 1);
  if (header.sizes.size() != n || header.types.size() != n || header.counts.size() != n)
    fail(path, "header: FIELDS (" + std::to_string(n) + "), SIZE (" +
                   std::to_string(header.sizes.size()) + "), TYPE (" +
                   std::to_string(header.types.size()) + ") and COUNT (" +
                   std::to_string(header.counts.size()) + ") disagree");
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint64_t s = header.sizes[k];
    const bool ok = header.types[k] == 'F' ? (s == 4 || s == 8)
                                           : (s == 1 || s == 2 || s == 4 || s == 8);
    if (!ok || header.counts[k] == 0)
      fail(path, "header: field '" + header.fields[k] + "' has an invalid SIZE/TYPE/COUNT");
  }
  if (!header.has_width)
    fail(path, "header has no WIDTH");
  // PCL holds WIDTH and HEIGHT in 32 bits; bounding them (and each point's size) keeps every
  // product below 2^64.
  constexpr std::uint64_t max32 = std::numeric_limits<std::uint32_t>::max();
  if (header.width > max32 || header.height > max32 || header.points > max32 ||
      header.width * header.height > max32)
    fail(path, "header: WIDTH, HEIGHT or POINTS above 2^32 - 1");
  for (std::size_t k = 0; k < n; ++k)
    if (header.counts[k] > (1u << 20))
      fail(path, "header: field '" + header.fields[k] + "' has COUNT above 2^20");
  if (!header.has_points)
    header.points = header.width * header.height;
  if (header.width * header.height != header.points)
    fail(path, "header: WIDTH × HEIGHT = " + std::to_string(header.width * header.height) +
                   " but POINTS = " + std::to_string(header.points));
  return header;
}

void
checkPcdData(const std::string& path, const std::string& text, const PcdHeader& header)
{
  std::uint64_t point_bytes = 0, values_per_point = 0;
  for (std::size_t k = 0; k < header.fields.size(); ++k) {
    point_bytes += header.sizes[k] * header.counts[k];
    values_per_point += header.counts[k];
  }
  const std::uint64_t expected = point_bytes * header.points;
  const std::size_t available = text.size() - header.data_offset;
  if (header.data == "binary") {
    if (available < expected)
      fail(path, "truncated: binary data starts at byte " + std::to_string(header.data_offset) +
                     " and needs " + std::to_string(expected) + " bytes for " +
                     std::to_string(header.points) + " points, but the file ends after " +
                     std::to_string(available) + " (at byte " + std::to_string(text.size()) +
                     ")");
    return;
  }
  if (header.data == "binary_compressed") {
    if (available < 8)
      fail(path, "truncated: the compressed-size words at byte " +
                     std::to_string(header.data_offset) + " are missing");
    std::uint32_t compressed = 0, uncompressed = 0;
    std::memcpy(&compressed, text.data() + header.data_offset, 4);
    std::memcpy(&uncompressed, text.data() + header.data_offset + 4, 4);
    if (uncompressed != expected)
      fail(path, "corrupt: byte " + std::to_string(header.data_offset + 4) +
                     " says " + std::to_string(uncompressed) + " uncompressed bytes, the header needs " +
                     std::to_string(expected));
    if (available - 8 < compressed)
      fail(path, "truncated: compressed data at byte " + std::to_string(header.data_offset + 8) +
                     " needs " + std::to_string(compressed) + " bytes, the file ends after " +
                     std::to_string(available - 8));
    return;
  }
  // ascii: one point a non-empty line, values_per_point numbers each.
  const std::vector<std::string> lines = splitLines(text.substr(header.data_offset));
  std::uint64_t seen = 0;
  for (std::size_t k = 0; k < lines.size(); ++k) {
    const std::vector<std::string> words = splitWords(lines[k]);
    if (words.empty())
      continue;
    const std::size_t line_number = header.data_line + 1 + k;
    if (seen == header.points)
      fail(path, "line " + std::to_string(line_number) + ": more data lines than POINTS = " +
                     std::to_string(header.points));
    if (words.size() != values_per_point)
      fail(path, "line " + std::to_string(line_number) + ": expected " +
                     std::to_string(values_per_point) + " values, found " +
                     std::to_string(words.size()));
    for (const std::string& word : words) {
      double v = 0.0;
      if (!parseNumber(word, v))
        fail(path, "line " + std::to_string(line_number) + ": '" + word + "' is not a number");
    }
    ++seen;
  }
  if (seen != header.points)
    fail(path, "truncated: " + std::to_string(seen) + " data lines after line " +
                   std::to_string(header.data_line) + ", POINTS = " +
                   std::to_string(header.points));
}

/** One scalar of a PCLPointCloud2 field, converted to float. */
float
readScalar(const std::uint8_t* p, std::uint8_t datatype)
{
  switch (datatype) {
  case pcl::PCLPointField::INT8: { std::int8_t v; std::memcpy(&v, p, 1); return static_cast<float>(v); }
  case pcl::PCLPointField::UINT8: { std::uint8_t v; std::memcpy(&v, p, 1); return static_cast<float>(v); }
  case pcl::PCLPointField::INT16: { std::int16_t v; std::memcpy(&v, p, 2); return static_cast<float>(v); }
  case pcl::PCLPointField::UINT16: { std::uint16_t v; std::memcpy(&v, p, 2); return static_cast<float>(v); }
  case pcl::PCLPointField::INT32: { std::int32_t v; std::memcpy(&v, p, 4); return static_cast<float>(v); }
  case pcl::PCLPointField::UINT32: { std::uint32_t v; std::memcpy(&v, p, 4); return static_cast<float>(v); }
  case pcl::PCLPointField::FLOAT32: { float v; std::memcpy(&v, p, 4); return v; }
  case pcl::PCLPointField::FLOAT64: { double v; std::memcpy(&v, p, 8); return static_cast<float>(v); }
  default: return std::numeric_limits<float>::quiet_NaN();
  }
}

/** Bytes of a PLY scalar type, 0 for an unknown type name. */
std::uint64_t
plyTypeSize(const std::string& type)
{
  for (const char* t : {"char", "int8", "uchar", "uint8"})
    if (type == t)
      return 1;
  for (const char* t : {"short", "int16", "ushort", "uint16"})
    if (type == t)
      return 2;
  for (const char* t : {"int", "int32", "uint", "uint32", "float", "float32"})
    if (type == t)
      return 4;
  return type == "double" || type == "float64" ? 8 : 0;
}

/** PCL's PLY parser aborts on an assert for a list property on the vertex element, skips lines
 * it does not know, and allocates whatever vertex count the header claims: accept only the
 * header lines of the PLY format, no vertex list property, and a vertex count the rest of the
 * file can hold, before PCL sees the file. */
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
    if (key == "format" && format.empty() && words.size() == 3 &&
        (words[1] == "ascii" || words[1] == "binary_little_endian" ||
         words[1] == "binary_big_endian"))
      format = words[1];
    else if (key == "element" && words.size() == 3 && parseCount(words[2], count)) {
      element = words[1];
      if (element == "vertex") {
        if (has_vertex)
          fail(path, where + "a second vertex element");
        has_vertex = true;
        vertices = count;
      }
    }
    else if (key == "property" && !element.empty() && words.size() == 3 &&
             plyTypeSize(words[1]) > 0) {
      if (element == "vertex") {
        vertex_bytes += plyTypeSize(words[1]);
        ++vertex_properties;
      }
    }
    else if (key == "property" && !element.empty() && words.size() == 5 && words[1] == "list" &&
             plyTypeSize(words[2]) > 0 && plyTypeSize(words[3]) > 0) {
      if (element == "vertex")
        fail(path, where + "list property '" + words[4] + "' on the vertex element");
    }
    else
      fail(path, where + "malformed or unknown header line '" + line.substr(0, 40) + "'");
  }
  if (format.empty())
    fail(path, "PLY header has no valid format line");
  // Every vertex needs vertex_bytes in binary, two characters a value in ascii.
  const std::uint64_t body = offset < text.size() ? text.size() - offset : 0;
  const std::uint64_t per_vertex = format == "ascii" ? 2 * vertex_properties : vertex_bytes;
  if (vertices > 0 && (per_vertex == 0 || vertices > body / per_vertex))
    fail(path, "PLY header claims " + std::to_string(vertices) + " vertices, the " +
                   std::to_string(body) + " bytes after the header cannot hold them");
}

bool
isKnownDatatype(std::uint8_t datatype)
{
  return datatype >= pcl::PCLPointField::INT8 && datatype <= pcl::PCLPointField::FLOAT64;
}

} // namespace

// ---- KITTI .bin ------------------------------------------------------------------------------

pcl::PointCloud<pcl::PointXYZI>::Ptr
loadKittiBin(const std::string& path)
{
  const std::string bytes = readWholeFile(path);
  if (bytes.size() % 16 != 0)
    fail(path, "size " + std::to_string(bytes.size()) +
                   " bytes is not a multiple of 16 (float32 x y z intensity); the last record "
                   "starting at byte " + std::to_string(bytes.size() - bytes.size() % 16) +
                   " is incomplete");
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZI>);
  const std::size_t n = bytes.size() / 16;
  cloud->resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    float v[4];
    std::memcpy(v, bytes.data() + 16 * i, 16);
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]) ||
        !std::isfinite(v[3]))
      fail(path, "point " + std::to_string(i) + " at byte " + std::to_string(16 * i) +
                     " has a non-finite value");
    pcl::PointXYZI& p = (*cloud)[i];
    p.x = v[0];
    p.y = v[1];
    p.z = v[2];
    p.intensity = v[3];
  }
  cloud->width = static_cast<std::uint32_t>(n);
  cloud->height = 1;
  cloud->is_dense = true;
  return cloud;
}

void
saveKittiBin(const std::string& path, const pcl::PointCloud<pcl::PointXYZI>& cloud)
{
  std::vector<float> data(4 * cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    data[4 * i + 0] = cloud[i].x;
    data[4 * i + 1] = cloud[i].y;
    data[4 * i + 2] = cloud[i].z;
    data[4 * i + 3] = cloud[i].intensity;
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out)
    fail(path, std::string("cannot open for writing (") + std::strerror(errno) + ")");
  out.write(reinterpret_cast<const char*>(data.data()),
            static_cast<std::streamsize>(data.size() * sizeof(float)));
  if (!out)
    fail(path, "write error");
}

// ---- PCD -------------------------------------------------------------------------------------

pcl::PointCloud<pcl::PointXYZI>::Ptr
loadPcd(const std::string& path)
{
  const std::string text = readWholeFile(path);
  const PcdHeader header = parsePcdHeader(path, text);
  checkPcdData(path, text, header);

  // PCL decodes the checked data under a canonical header written from the checked one, never
  // the file's own header: PCL's header parser reads lines ours rejects or skips (a malformed
  // VIEWPOINT, say) differently, and crashed on such files.
  std::ostringstream canonical;
  canonical << "VERSION 0.7\nFIELDS";
  for (const std::string& f : header.fields)
    canonical << ' ' << f;
  canonical << "\nSIZE";
  for (const std::uint64_t v : header.sizes)
    canonical << ' ' << v;
  canonical << "\nTYPE";
  for (const char t : header.types)
    canonical << ' ' << t;
  canonical << "\nCOUNT";
  for (const std::uint64_t v : header.counts)
    canonical << ' ' << v;
  canonical << "\nWIDTH " << header.width << "\nHEIGHT " << header.height
            << "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << header.points << "\nDATA " << header.data
            << "\n";
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  std::istringstream canonical_stream(canonical.str());
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int pcd_version = 0, data_type = 0;
  unsigned int data_index = 0;
  int decoded = reader.readHeader(
      canonical_stream, blob, origin, orientation, pcd_version, data_type, data_index);
  if (decoded >= 0 && header.data == "ascii") {
    std::istringstream body(text.substr(header.data_offset));
    decoded = reader.readBodyASCII(body, blob, pcd_version);
  }
  else if (decoded >= 0)
    decoded = reader.readBodyBinary(reinterpret_cast<const unsigned char*>(text.data()), blob,
                                    pcd_version, header.data == "binary_compressed",
                                    static_cast<unsigned int>(header.data_offset));
  if (decoded < 0)
    fail(path, "PCL could not decode the " + header.data + " data starting at byte " +
                   std::to_string(header.data_offset) + " (corrupt file)");

  const pcl::PCLPointField* fx = nullptr;
  const pcl::PCLPointField* fy = nullptr;
  const pcl::PCLPointField* fz = nullptr;
  const pcl::PCLPointField* fi = nullptr;
  for (const pcl::PCLPointField& f : blob.fields) {
    if (f.name == "x") fx = &f;
    else if (f.name == "y") fy = &f;
    else if (f.name == "z") fz = &f;
    else if (f.name == "intensity") fi = &f;
  }
  if (!fx || !fy || !fz)
    fail(path, "has no x, y and z fields");
  for (const pcl::PCLPointField* f : {fx, fy, fz, fi})
    if (f && (!isKnownDatatype(f->datatype) || f->offset >= blob.point_step))
      fail(path, "field '" + f->name + "' has an unsupported type");

  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  if (blob.data.size() < n * blob.point_step)
    fail(path, "decoded data is shorter than POINTS × point size (corrupt file)");
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZI>);
  cloud->resize(n);
  bool dense = true;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* base = blob.data.data() + i * blob.point_step;
    pcl::PointXYZI& p = (*cloud)[i];
    p.x = readScalar(base + fx->offset, fx->datatype);
    p.y = readScalar(base + fy->offset, fy->datatype);
    p.z = readScalar(base + fz->offset, fz->datatype);
    p.intensity = fi ? readScalar(base + fi->offset, fi->datatype) : 0.0f;
    dense = dense && std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
  }
  cloud->width = blob.width;
  cloud->height = blob.height;
  cloud->is_dense = dense;
  return cloud;
}

// ---- poses and calibration -------------------------------------------------------------------

PoseVector
loadKittiPoses(const std::string& path)
{
  const std::vector<std::string> lines = splitLines(readWholeFile(path));
  PoseVector poses;
  std::size_t first_blank = 0;
  for (std::size_t k = 0; k < lines.size(); ++k) {
    const std::vector<std::string> words = splitWords(lines[k]);
    if (words.empty()) {
      if (first_blank == 0)
        first_blank = k + 1;
      continue;
    }
    if (first_blank != 0)
      fail(path, "line " + std::to_string(first_blank) +
                     ": blank line inside the pose list (frame numbering would shift)");
    double v[12];
    parseFiniteNumbers(path, k + 1, words, 0, 12, v);
    poses.push_back(matrixFromRowMajor3x4(v));
  }
  if (poses.empty())
    fail(path, "no poses (empty file)");
  return poses;
}

void
saveKittiPoses(const std::string& path, const PoseVector& poses)
{
  std::FILE* file = std::fopen(path.c_str(), "w");
  if (!file)
    fail(path, std::string("cannot open for writing (") + std::strerror(errno) + ")");
  bool ok = true;
  for (const Eigen::Matrix4d& T : poses) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c)
        ok = ok && std::fprintf(file, (r == 2 && c == 3) ? "%.9e\n" : "%.9e ", T(r, c)) > 0;
  }
  ok = (std::fclose(file) == 0) && ok;
  if (!ok)
    fail(path, "write error");
}

Eigen::Matrix4d
loadKittiCalibration(const std::string& path)
{
  const std::vector<std::string> lines = splitLines(readWholeFile(path));
  bool have_r = false, have_t = false;
  double r[9], t[3];
  for (std::size_t k = 0; k < lines.size(); ++k) {
    const std::vector<std::string> words = splitWords(lines[k]);
    if (words.empty())
      continue;
    if (words[0] == "Tr:") {
      double v[12];
      parseFiniteNumbers(path, k + 1, words, 1, 12, v);
      return matrixFromRowMajor3x4(v);
    }
    if (words[0] == "R:") {
      parseFiniteNumbers(path, k + 1, words, 1, 9, r);
      have_r = true;
    }
    else if (words[0] == "T:") {
      parseFiniteNumbers(path, k + 1, words, 1, 3, t);
      have_t = true;
    }
  }
  if (!have_r || !have_t)
    fail(path, "no 'Tr:' line (odometry calib.txt) and no 'R:'/'T:' pair (calib_velo_to_cam.txt)");
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j)
      m(i, j) = r[3 * i + j];
    m(i, 3) = t[i];
  }
  return m;
}

Eigen::Matrix4d
kitti00VelodyneToCamera()
{
  static const double tr[12] = {4.276802385584e-04,  -9.999672484946e-01, -8.084491683471e-03,
                                -1.198459927713e-02, -7.210626507497e-03, 8.081198471645e-03,
                                -9.999413164504e-01, -5.403984729748e-02, 9.999738645903e-01,
                                4.859485810390e-04,  -7.206933692422e-03, -2.921968648686e-01};
  return matrixFromRowMajor3x4(tr);
}

PoseVector
cameraToLidarPoses(const PoseVector& camera_poses, const Eigen::Matrix4d& velo_to_cam)
{
  const Eigen::Matrix4d inverse = velo_to_cam.inverse();
  PoseVector lidar;
  lidar.reserve(camera_poses.size());
  for (const Eigen::Matrix4d& T : camera_poses)
    lidar.push_back(inverse * T * velo_to_cam);
  return lidar;
}

// ---- LidarSequence ---------------------------------------------------------------------------

LidarSequence::LidarSequence(const std::string& folder)
{
  fs::path dir(folder);
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    fail(folder, "is not a folder");
  for (const char* sub : {"velodyne", "pcd"})
    if (fs::is_directory(dir / sub, ec)) {
      dir /= sub;
      break;
    }
  std::vector<std::string> pcd, bin;
  for (const fs::directory_entry& entry : fs::directory_iterator(dir, ec)) {
    if (!entry.is_regular_file(ec))
      continue;
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (ext == ".pcd")
      pcd.push_back(entry.path().string());
    else if (ext == ".bin")
      bin.push_back(entry.path().string());
  }
  if (ec)
    fail(dir.string(), "cannot list folder (" + ec.message() + ")");
  if (!pcd.empty() && !bin.empty())
    fail(dir.string(), "holds both .pcd and .bin files; point to one kind");
  if (pcd.empty() && bin.empty())
    fail(dir.string(), "holds no .pcd or .bin frames");
  folder_ = dir.string();
  format_ = pcd.empty() ? Format::KITTI_BIN : Format::PCD;
  frame_paths_ = pcd.empty() ? bin : pcd;
  std::sort(frame_paths_.begin(), frame_paths_.end());
}

pcl::PointCloud<pcl::PointXYZI>::Ptr
LidarSequence::load(std::size_t i) const
{
  if (i >= frame_paths_.size())
    throw std::out_of_range("pcl_wgicp::LidarSequence::load: frame " + std::to_string(i) +
                            " of a " + std::to_string(frame_paths_.size()) + "-frame sequence");
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud = format_ == Format::PCD
                                                   ? loadPcd(frame_paths_[i])
                                                   : loadKittiBin(frame_paths_[i]);
  cloud->header.seq = static_cast<std::uint32_t>(i);
  cloud->header.frame_id = "velodyne";
  return cloud;
}

pcl::PointCloud<pcl::PointXYZI>::Ptr
loadPly(const std::string& path)
{
  if (!std::filesystem::is_regular_file(path))
    throw SequenceError(path + ": cannot open for reading");
  checkPlyHeader(path, readWholeFile(path));
  pcl::PCLPointCloud2 blob;
  if (pcl::io::loadPLYFile(path, blob) < 0)
    throw SequenceError(path + ": PCL could not read this PLY file (corrupt or unsupported)");
  for (pcl::PCLPointField& f : blob.fields)
    if (f.name == "scalar_intensity")
      f.name = "intensity";
  bool has_xyz = false;
  for (const pcl::PCLPointField& f : blob.fields)
    has_xyz = has_xyz || f.name == "x";
  if (!has_xyz)
    throw SequenceError(path + ": has no x, y, z vertex properties");
  // PCL's PLY reader can leave the data shorter than its own width × height × point_step, and
  // fromPCLPointCloud2 indexes an empty cloud: check both before converting.
  const std::uint64_t n = static_cast<std::uint64_t>(blob.width) * blob.height;
  if (blob.data.size() < n * blob.point_step)
    throw SequenceError(path + ": vertex data is shorter than the header's vertex count");
  for (const pcl::PCLPointField& f : blob.fields)
    if (f.offset + static_cast<std::uint64_t>(pcl::getFieldSize(f.datatype)) * f.count >
        blob.point_step)
      throw SequenceError(path + ": vertex property '" + f.name + "' lies outside the vertex");
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZI>);
  if (n == 0)
    return cloud;
  pcl::fromPCLPointCloud2(blob, *cloud);
  return cloud;
}

pcl::PointCloud<pcl::PointXYZI>::Ptr
loadCloud(const std::string& path)
{
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) {
    return static_cast<char>(std::tolower(c));
  });
  if (ext == ".pcd")
    return loadPcd(path);
  if (ext == ".ply")
    return loadPly(path);
  if (ext == ".bin")
    return loadKittiBin(path);
  throw SequenceError(path + ": unknown extension (use .pcd, .ply or KITTI .bin)");
}

} // namespace pcl_wgicp
