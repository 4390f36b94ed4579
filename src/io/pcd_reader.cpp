#include <pcl_wgicp/io/pcd_reader.h>

#include <pcl_wgicp/common/spare_buffers.h>

#include "text_file.h"

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <utility>
#include <vector>

namespace pcl_wgicp
{
namespace io
{

namespace
{

using detail::fail;
using detail::parseNumber;
using detail::readWholeFile;
using detail::splitLines;
using detail::splitWords;

/** The T stored (in host byte order) at p, as a double. */
template <typename T>
double
scalarAt(const std::uint8_t* p)
{
  T v;
  std::memcpy(&v, p, sizeof v);
  return static_cast<double>(v);
}

/** One scalar of a PCLPointCloud2 field, as a double (exact for every PCD type). */
double
readScalar(const std::uint8_t* p, std::uint8_t datatype)
{
  switch (datatype) {
  case pcl::PCLPointField::INT8:
    return scalarAt<std::int8_t>(p);
  case pcl::PCLPointField::UINT8:
    return scalarAt<std::uint8_t>(p);
  case pcl::PCLPointField::INT16:
    return scalarAt<std::int16_t>(p);
  case pcl::PCLPointField::UINT16:
    return scalarAt<std::uint16_t>(p);
  case pcl::PCLPointField::INT32:
    return scalarAt<std::int32_t>(p);
  case pcl::PCLPointField::UINT32:
    return scalarAt<std::uint32_t>(p);
  case pcl::PCLPointField::FLOAT32:
    return scalarAt<float>(p);
  case pcl::PCLPointField::FLOAT64:
    return scalarAt<double>(p);
  default:
    return std::numeric_limits<double>::quiet_NaN();
  }
}

} // namespace

bool
isTimeField(const std::string& name)
{
  return name == "t" || name == "time" || name == "timestamp" || name == "time_stamp";
}

namespace
{

/** The word after `key` on the header line starting with it ("?" if none). */
std::string
headerWord(const std::string& path, const std::string& key)
{
  std::ifstream in(path, std::ios::binary);
  std::string line;
  for (int n = 0; n < 64 && std::getline(in, line); ++n)
    if (line.rfind(key + " ", 0) == 0)
      return line.substr(key.size() + 1, 32);
  return "?";
}

/** PCL's readHeader sizes (and zeroes) the data buffer from the header's point count
 * before it reads a byte of the data: a corrupt count must not make it allocate
 * gigabytes, which on a machine that overcommits memory would not even fail. Every
 * point takes at least one byte of the file, and LZF compresses by at most about
 * 90:1, so a header claiming more than 128 points per byte of the file is corrupt. */
void
checkClaimedPoints(const std::string& path)
{
  std::error_code error;
  const std::uintmax_t bytes = std::filesystem::file_size(path, error);
  if (error)
    return; // the reader reports what it cannot read
  // One pass over the header (its first 64 lines, as headerWord reads them); the first
  // line of each key counts, and a word that is no number counts as 0.
  std::uint64_t width = 0, height = 0, points = 0;
  bool seen[3] = { false, false, false };
  std::ifstream in(path, std::ios::binary);
  std::string line;
  for (int n = 0; n < 64 && std::getline(in, line) && line.rfind("DATA", 0) != 0; ++n) {
    const std::size_t space = line.find(' ');
    const std::string key = line.substr(0, space);
    const int k = key == "WIDTH" ? 0 : key == "HEIGHT" ? 1 : key == "POINTS" ? 2 : -1;
    if (k < 0 || space == std::string::npos || seen[k])
      continue;
    seen[k] = true;
    const std::uint64_t value = std::strtoull(line.c_str() + space + 1, nullptr, 10);
    (k == 0 ? width : k == 1 ? height : points) = value;
  }
  const std::uint64_t by_size
      = height == 0 || width <= std::numeric_limits<std::uint64_t>::max() / height
            ? width * height
            : std::numeric_limits<std::uint64_t>::max();
  if (std::max(points, by_size) / 128 > bytes)
    fail(path,
         "the header claims more points (WIDTH " + std::to_string(width) + " x HEIGHT "
             + std::to_string(height) + ", POINTS " + std::to_string(points)
             + ") than the file's " + std::to_string(bytes)
             + " bytes can hold (a corrupt header)");
}

bool
isKnownDatatype(std::uint8_t datatype)
{
  return datatype >= pcl::PCLPointField::INT8
         && datatype <= pcl::PCLPointField::FLOAT64;
}

/** PCL 1.13 reads ascii lines with too few values, and words that are not numbers,
 * without an error (it warns, or silently stores 0): check the data section here so
 * a malformed ascii file is an error naming the line. */
void
checkAsciiData(const std::string& path,
               std::size_t data_offset,
               std::uint64_t points,
               std::uint64_t values_per_point)
{
  const std::string text = readWholeFile(path);
  const std::size_t data_line = static_cast<std::size_t>(std::count(
      text.begin(), text.begin() + std::min(data_offset, text.size()), '\n'));
  const std::vector<std::string> lines = splitLines(text.substr(data_offset));
  std::uint64_t seen = 0;
  for (std::size_t k = 0; k < lines.size(); ++k) {
    const std::vector<std::string> words = splitWords(lines[k]);
    if (words.empty())
      continue;
    const std::size_t line_number = data_line + 1 + k;
    if (seen == points)
      fail(path,
           "line " + std::to_string(line_number)
               + ": more data lines than POINTS = " + std::to_string(points));
    if (words.size() != values_per_point)
      fail(path,
           "line " + std::to_string(line_number) + ": expected "
               + std::to_string(values_per_point) + " values, found "
               + std::to_string(words.size()));
    for (const std::string& word : words) {
      double v = 0.0;
      if (!parseNumber(word, v))
        fail(path,
             "line " + std::to_string(line_number) + ": '" + word
                 + "' is not a number");
    }
    ++seen;
  }
  if (seen != points)
    fail(path,
         "truncated: " + std::to_string(seen) + " data lines after line "
             + std::to_string(data_line) + ", POINTS = " + std::to_string(points));
}

/** What is wrong with a binary or binary_compressed data section, in words with
 * byte offsets. `definite` is false when its sizes agree with the header and only
 * decoding can tell; the text then says it could not be decoded. */
struct DataSectionCheck {
  bool definite = true;
  std::string text;
};

DataSectionCheck
checkDataSection(const std::string& path,
                 int data_type,
                 std::size_t data_offset,
                 std::uint64_t expected,
                 std::uint64_t points)
{
  std::error_code ec;
  const std::uint64_t size = std::filesystem::file_size(path, ec);
  const std::uint64_t available = size > data_offset ? size - data_offset : 0;
  if (data_type == 1) {
    if (available < expected)
      return { true,
               "truncated: binary data starts at byte " + std::to_string(data_offset)
                   + " and needs " + std::to_string(expected) + " bytes for "
                   + std::to_string(points) + " points, but the file ends after "
                   + std::to_string(available) + " (at byte " + std::to_string(size)
                   + ")" };
    return { false,
             "PCL could not decode the binary data starting at byte "
                 + std::to_string(data_offset) };
  }
  if (available < 8)
    return { true,
             "truncated: the compressed-size words at byte "
                 + std::to_string(data_offset) + " are missing" };
  std::uint32_t sizes[2] = { 0, 0 }; // compressed, uncompressed
  std::ifstream in(path, std::ios::binary);
  in.seekg(static_cast<std::streamoff>(data_offset));
  in.read(reinterpret_cast<char*>(sizes), sizeof sizes);
  if (available - 8 < sizes[0])
    return { true,
             "truncated: compressed data at byte " + std::to_string(data_offset + 8)
                 + " needs " + std::to_string(sizes[0]) + " bytes, the file ends after "
                 + std::to_string(available - 8) };
  if (sizes[1] != expected)
    return { true,
             "corrupt: byte " + std::to_string(data_offset + 4) + " says "
                 + std::to_string(sizes[1]) + " uncompressed bytes, the header needs "
                 + std::to_string(expected) };
  return { false,
           "corrupt: the compressed data at byte " + std::to_string(data_offset + 8)
               + " does not decompress to the " + std::to_string(expected)
               + " bytes the header needs" };
}

} // namespace

pcl::PointCloud<pcl::PointXYZI>::Ptr
loadPcd(const std::string& path, PointTimes* times)
{
  if (times) {
    times->field.clear();
    times->values.clear();
  }
  if (!std::ifstream(path, std::ios::binary))
    fail(path, std::string("cannot open for reading (") + std::strerror(errno) + ")");
  // The file's bytes and the cloud's points reuse the storage of earlier reads on this
  // thread (common/spare_buffers.h): a sequence reader would otherwise fault in some
  // megabytes of fresh memory per scan.
  using Bytes = std::vector<std::uint8_t>;
  using Points = pcl::PointCloud<pcl::PointXYZI>::VectorType;
  pcl::PCDReader reader;
  pcl::PCLPointCloud2 blob;
  blob.data = common::SpareBuffers<Bytes>::take(0);
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0, data_type = 0;
  unsigned int data_offset = 0;
  int header_status = -1;
  checkClaimedPoints(path);
  try {
    header_status = reader.readHeader(
        path, blob, origin, orientation, version, data_type, data_offset);
  } catch (const std::bad_alloc&) { // PCL sizes the data buffer from the header
    fail(path,
         "the header claims " + headerWord(path, "POINTS")
             + " points, more than memory can hold (a corrupt header)");
  }
  if (header_status < 0)
    fail(path,
         "PCL's PCD reader rejects the header (FIELDS, SIZE, TYPE and COUNT need one "
         "entry per field, WIDTH x HEIGHT must equal POINTS)");
  // PCL 1.13 accepts a header without FIELDS or DATA line (and then crashes reading
  // it).
  if (blob.fields.empty() || data_offset == 0)
    fail(path,
         "no FIELDS or no DATA line in the header (not a PCD file, or a truncated "
         "header)");
  // PCL 1.13 accepts a TYPE/SIZE pair it cannot decode (and reads garbage).
  std::uint64_t values_per_point = 0;
  for (const pcl::PCLPointField& f : blob.fields) {
    if (!isKnownDatatype(f.datatype))
      fail(path, "header: field '" + f.name + "' has an invalid SIZE/TYPE");
    values_per_point += f.count;
  }
  const std::uint64_t points = static_cast<std::uint64_t>(blob.width) * blob.height;
  if (data_type == 0)
    checkAsciiData(path, data_offset, points, values_per_point);
  const std::uint64_t expected = static_cast<std::uint64_t>(blob.point_step) * points;
  // Sizes first: PCL would allocate the data section the header claims (a header
  // claiming 4e9 points is std::bad_alloc) before finding the file too short.
  if (data_type != 0) {
    const DataSectionCheck check
        = checkDataSection(path, data_type, data_offset, expected, points);
    if (check.definite)
      fail(path, check.text);
  }
  if (reader.read(path, blob) < 0)
    fail(path, checkDataSection(path, data_type, data_offset, expected, points).text);

  const pcl::PCLPointField* fx = nullptr;
  const pcl::PCLPointField* fy = nullptr;
  const pcl::PCLPointField* fz = nullptr;
  const pcl::PCLPointField* fi = nullptr;
  const pcl::PCLPointField* ft = nullptr;
  for (const pcl::PCLPointField& f : blob.fields) {
    if (times && !ft && isTimeField(f.name))
      ft = &f;
    if (f.name == "x")
      fx = &f;
    else if (f.name == "y")
      fy = &f;
    else if (f.name == "z")
      fz = &f;
    else if (f.name == "intensity")
      fi = &f;
  }
  if (!fx || !fy || !fz)
    fail(path, "has no x, y and z fields");
  for (const pcl::PCLPointField* f : { fx, fy, fz, fi, ft })
    if (f && (!isKnownDatatype(f->datatype) || f->offset >= blob.point_step))
      fail(path, "field '" + f->name + "' has an unsupported type");

  const std::size_t n = static_cast<std::size_t>(blob.width) * blob.height;
  if (blob.data.size() < n * blob.point_step)
    fail(path, "decoded data is shorter than POINTS × point size (corrupt file)");
  pcl::PointCloud<pcl::PointXYZI>::Ptr cloud(
      new pcl::PointCloud<pcl::PointXYZI>, [](pcl::PointCloud<pcl::PointXYZI>* c) {
        common::SpareBuffers<Points>::keep(std::move(c->points));
        delete c;
      });
  cloud->points = common::SpareBuffers<Points>::take(n);
  if (ft) {
    times->field = ft->name;
    times->values.resize(n);
  }
  cloud->resize(n);
  bool dense = true;
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint8_t* base = blob.data.data() + i * blob.point_step;
    pcl::PointXYZI& p = (*cloud)[i];
    p.x = static_cast<float>(readScalar(base + fx->offset, fx->datatype));
    p.y = static_cast<float>(readScalar(base + fy->offset, fy->datatype));
    p.z = static_cast<float>(readScalar(base + fz->offset, fz->datatype));
    p.intensity
        = fi ? static_cast<float>(readScalar(base + fi->offset, fi->datatype)) : 0.0f;
    if (ft)
      times->values[i] = readScalar(base + ft->offset, ft->datatype);
    dense = dense && std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
  }
  cloud->width = blob.width;
  cloud->height = blob.height;
  cloud->is_dense = dense;
  common::SpareBuffers<Bytes>::keep(std::move(blob.data));
  return cloud;
}

} // namespace io
} // namespace pcl_wgicp
