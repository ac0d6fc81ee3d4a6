#include "vision/shape/shape_input.h"

#include <fcntl.h>
#include <pcl/PCLPointCloud2.h>
#include <pcl/PolygonMesh.h>
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/io/vtk_lib_io.h>
#include <unistd.h>
#include <vtkObject.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/string_view.h"

namespace vision {
namespace {

// ASCII STL and OBJ carry no counts to check, so their size is what bounds the readers' memory.
constexpr size_t kMaxFileBytes = size_t{512} << 20;
// Real PLY and PCD headers are a few hundred bytes; the scan never looks further than this.
constexpr size_t kMaxHeaderBytes = size_t{64} << 10;
constexpr int64_t kMaxFieldsOrProperties = 1024;
constexpr int64_t kMaxPcdFieldCount = int64_t{1} << 20;  // elements in one PCD field (COUNT)
constexpr double kUnitTolerance = 1e-3;  // |n| further than this from 1 counts as "normalised"
constexpr uint32_t kSampleSeed = 0x5eed5eed;

// Debian's Abseil has its own string_view: StrCat does not take std::string_view.
absl::string_view Av(std::string_view s) { return absl::string_view(s.data(), s.size()); }

absl::Status Invalid(std::string_view format, std::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat(Av(format), ": ", Av(what)));
}

bool IsSpace(char c) {
  return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\v' || c == '\f';
}

// Whitespace-separated tokens, as both PCL readers tokenise header lines (isspace in "C").
std::vector<std::string_view> Tokens(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsSpace(line[i])) ++i;
    size_t j = i;
    while (j < line.size() && !IsSpace(line[j])) ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

// Plain decimal digits only: PCL parses counts with operator>> into unsigned types, where "-1"
// silently becomes 2^64 - 1, so anything but digits is refused here.
bool ParseCount(std::string_view s, int64_t max, int64_t* out) {
  if (s.empty() || s.size() > 19) return false;
  int64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
    if (v > max) return false;
  }
  *out = v;
  return true;
}

// a * b + c <= limit without overflow (all non-negative).
bool FitsMulAdd(int64_t a, int64_t b, int64_t c, int64_t limit) {
  if (a < 0 || b < 0 || c < 0 || c > limit) return false;
  if (a == 0 || b == 0) return true;
  return a <= (limit - c) / b;
}

// One line ending at '\n' (not included); `next` is the offset after the '\n', npos if none.
std::string_view LineAt(std::string_view bytes, size_t pos, size_t* next) {
  const size_t nl = bytes.find('\n', pos);
  if (nl == std::string_view::npos) {
    *next = std::string_view::npos;
    return bytes.substr(pos);
  }
  *next = nl + 1;
  return bytes.substr(pos, nl - pos);
}

// ---------------------------------------------------------------------------------------------
// PLY header scan: the element counts PCL will trust, checked against limits and bytes present.

int ScalarSize(std::string_view type) {
  if (type == "char" || type == "int8" || type == "uchar" || type == "uint8") return 1;
  if (type == "short" || type == "int16" || type == "ushort" || type == "uint16") return 2;
  if (type == "int" || type == "int32" || type == "uint" || type == "uint32" || type == "float" ||
      type == "float32") {
    return 4;
  }
  if (type == "double" || type == "float64") return 8;
  return 0;
}

// PCL's PLY parser accepts only unsigned list size types.
int ListSizeTypeSize(std::string_view type) {
  if (type == "uchar" || type == "uint8") return 1;
  if (type == "ushort" || type == "uint16") return 2;
  if (type == "uint" || type == "uint32") return 4;
  return 0;
}

struct PlyElement {
  std::string name;
  int64_t count = 0;
  int64_t min_binary_bytes = 0;  // per element: scalars exactly, lists at least their count
  int64_t min_ascii_values = 0;  // per element: scalars and list counts
  std::vector<std::string> properties;
};

absl::Status CheckPlyHeader(std::string_view bytes, const ShapeFileLimits& limits,
                            int64_t* face_count) {
  constexpr std::string_view kFmt = "PLY";
  // PCL reads the 3 magic bytes and skips one more before reading lines.
  if (bytes.size() < 4 || bytes.substr(0, 3) != "ply" || (bytes[3] != '\n' && bytes[3] != '\r')) {
    return Invalid(kFmt, "the file does not start with the line 'ply'");
  }
  enum class Format { kNone, kAscii, kBinary } format = Format::kNone;
  std::vector<PlyElement> elements;
  int64_t obj_cols = -1, obj_rows = -1;
  size_t pos = 4;
  size_t data_start = std::string_view::npos;
  while (pos != std::string_view::npos && pos < bytes.size()) {
    if (pos > kMaxHeaderBytes) break;
    size_t next = 0;
    const std::string_view line = LineAt(bytes, pos, &next);
    pos = next;
    const std::vector<std::string_view> t = Tokens(line);
    if (t.empty()) continue;  // PCL ignores blank lines
    if (t[0] == "end_header") {
      if (next == std::string_view::npos) return Invalid(kFmt, "no data after 'end_header'");
      data_start = next;
      break;
    }
    if (t[0] == "format") {
      if (format != Format::kNone) return Invalid(kFmt, "two 'format' lines");
      if (t.size() != 3 || t[2] != "1.0") {
        return Invalid(kFmt, "the format line must read 'format <ascii|binary_*> 1.0'");
      }
      if (t[1] == "ascii") {
        format = Format::kAscii;
      } else if (t[1] == "binary_little_endian" || t[1] == "binary_big_endian") {
        format = Format::kBinary;
      } else {
        return Invalid(kFmt, absl::StrCat("unknown format '", Av(t[1]), "'"));
      }
    } else if (t[0] == "element") {
      if (t.size() != 3) return Invalid(kFmt, "an element line must read 'element NAME COUNT'");
      PlyElement e;
      e.name = std::string(t[1]);
      if (!ParseCount(t[2], std::numeric_limits<int64_t>::max() / 16, &e.count)) {
        return Invalid(kFmt, absl::StrCat("element '", e.name, "' has count '", Av(t[2]),
                                          "': not a non-negative integer in range"));
      }
      for (const PlyElement& other : elements) {
        if (other.name == e.name) return Invalid(kFmt, "element '" + e.name + "' appears twice");
      }
      // range_grid rows hold indices PCL copies through without a bounds check that survives 32-bit
      // wrap-around; organised PLY clouds are not a model format we need.
      if (e.name == "range_grid") return Invalid(kFmt, "the 'range_grid' element is unsupported");
      elements.push_back(std::move(e));
    } else if (t[0] == "property") {
      if (elements.empty()) return Invalid(kFmt, "a property line comes before any element");
      PlyElement& e = elements.back();
      std::string_view name;
      if (t.size() >= 2 && t[1] == "list") {
        if (t.size() != 5) {
          return Invalid(kFmt, "a list property must read 'property list SIZETYPE TYPE NAME'");
        }
        const int count_size = ListSizeTypeSize(t[2]);
        if (count_size == 0 || ScalarSize(t[3]) == 0) {
          return Invalid(kFmt, absl::StrCat("unsupported list types '", Av(t[2]), " ", Av(t[3]),
                                            "' (size type must be uchar, ushort or uint)"));
        }
        // PCL sizes the whole vertex buffer from the first vertex's list length.
        if (e.name == "vertex") {
          return Invalid(kFmt, absl::StrCat("list property '", Av(t[4]),
                                            "' in element vertex is unsupported"));
        }
        e.min_binary_bytes += count_size;
        e.min_ascii_values += 1;
        name = t[4];
      } else {
        if (t.size() != 3) return Invalid(kFmt, "a property must read 'property TYPE NAME'");
        const int size = ScalarSize(t[1]);
        if (size == 0) return Invalid(kFmt, absl::StrCat("unknown property type '", Av(t[1]), "'"));
        e.min_binary_bytes += size;
        e.min_ascii_values += 1;
        name = t[2];
      }
      for (const std::string& p : e.properties) {
        if (p == name) {
          return Invalid(
              kFmt, absl::StrCat("property '", Av(name), "' appears twice in element ", e.name));
        }
      }
      if (static_cast<int64_t>(e.properties.size()) >= kMaxFieldsOrProperties) {
        return Invalid(kFmt, "too many properties in element " + e.name);
      }
      e.properties.emplace_back(name);
    } else if (t[0] == "obj_info") {
      // PCL sizes the vertex buffer from num_cols * num_rows when they are given.
      if (t.size() >= 3 && (t[1] == "num_cols" || t[1] == "num_rows")) {
        int64_t v = 0;
        if (!ParseCount(t[2], std::numeric_limits<int32_t>::max(), &v)) {
          return Invalid(kFmt, absl::StrCat("obj_info ", Av(t[1]), " '", Av(t[2]),
                                            "' is not a non-negative integer in range"));
        }
        (t[1] == "num_cols" ? obj_cols : obj_rows) = v;
      }
    }
    // "comment" and unknown keywords: PCL ignores them, so does the scan.
  }
  if (data_start == std::string_view::npos) {
    return Invalid(kFmt, "no 'end_header' line in the first 64 KiB (truncated or not PLY)");
  }
  if (format == Format::kNone) return Invalid(kFmt, "no 'format' line in the header");
  const PlyElement* vertex = nullptr;
  *face_count = 0;
  for (const PlyElement& e : elements) {
    if (e.name == "vertex") vertex = &e;
    if (e.name == "face") *face_count = e.count;
    if (e.count > 0 && e.properties.empty()) {
      return Invalid(kFmt, "element '" + e.name + "' has a count but no properties");
    }
  }
  if (vertex == nullptr) return Invalid(kFmt, "no 'element vertex' in the header");
  if (vertex->count > limits.max_points) {
    return Invalid(kFmt, absl::StrCat("the header claims ", vertex->count,
                                      " vertices; the limit is ", limits.max_points));
  }
  if (*face_count > limits.max_faces) {
    return Invalid(kFmt, absl::StrCat("the header claims ", *face_count, " faces; the limit is ",
                                      limits.max_faces));
  }
  const int64_t cols = obj_cols > 0 ? obj_cols : 1;
  const int64_t rows = obj_rows > 0 ? obj_rows : 1;
  if ((obj_cols > 0 || obj_rows > 0) && cols * rows > std::max<int64_t>(vertex->count, 1)) {
    return Invalid(kFmt, absl::StrCat("obj_info num_cols x num_rows (", cols, " x ", rows,
                                      ") exceeds the vertex count ", vertex->count));
  }
  const int64_t available = static_cast<int64_t>(bytes.size() - data_start);
  int64_t needed = 0;
  for (const PlyElement& e : elements) {
    const int64_t per = format == Format::kBinary ? e.min_binary_bytes : 2 * e.min_ascii_values;
    if (!FitsMulAdd(e.count, per, needed, std::numeric_limits<int64_t>::max() / 2)) {
      return Invalid(kFmt, "element '" + e.name + "' claims an impossible number of bytes");
    }
    needed += e.count * per;
  }
  // The last ASCII value of the file may lack its trailing newline.
  if (format == Format::kAscii && needed > 0) --needed;
  if (needed > available) {
    return Invalid(kFmt, absl::StrCat("the header's element counts need at least ", needed,
                                      " bytes of data but only ", available,
                                      " follow 'end_header' (truncated file or wrong counts)"));
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------------------------
// PCD header scan. PCL resizes its buffer at the POINTS line and, for binary_compressed, to the
// stored uncompressed size, so both must be proven consistent with the bytes first.

bool IsPcdKeywordPrefix(std::string_view token) {
  // PCL matches header keywords by prefix ("POINTSX" is POINTS), and '#' starts a comment.
  static constexpr std::array<std::string_view, 11> kKeywords = {
      "VERSION", "FIELDS", "COLUMNS",   "SIZE",   "TYPE", "COUNT",
      "WIDTH",   "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
  if (!token.empty() && token[0] == '#') return true;
  for (std::string_view k : kKeywords) {
    if (token.substr(0, k.size()) == k) return true;
  }
  return false;
}

absl::Status CheckPcdHeader(std::string_view bytes, const ShapeFileLimits& limits) {
  constexpr std::string_view kFmt = "PCD";
  int64_t n_fields = -1;
  std::vector<int64_t> sizes, counts;
  std::vector<char> types;
  int64_t width = -1, height = -1, points = -1;
  enum class Data { kNone, kAscii, kBinary, kCompressed } data = Data::kNone;
  size_t data_start = 0;
  size_t pos = 0;
  while (pos != std::string_view::npos && pos < bytes.size() && pos <= kMaxHeaderBytes) {
    size_t next = 0;
    const std::string_view line = LineAt(bytes, pos, &next);
    pos = next;
    if (line.empty()) continue;  // PCL skips only truly empty lines
    for (char c : line) {
      if (c == '\v' || c == '\f' || c == '\0') {
        return Invalid(kFmt, "control characters in a header line");
      }
    }
    const std::vector<std::string_view> t = Tokens(line);
    if (t.empty()) return Invalid(kFmt, "a blank header line (PCL would end the header there)");
    const std::string_view key = t[0];
    if (key[0] == '#' || key == "VERSION") continue;
    if (key == "FIELDS" || key == "COLUMNS") {
      if (n_fields >= 0) return Invalid(kFmt, "FIELDS given twice");
      n_fields = static_cast<int64_t>(t.size()) - 1;
      if (n_fields < 1 || n_fields > kMaxFieldsOrProperties) {
        return Invalid(kFmt, "FIELDS must name between 1 and 1024 fields");
      }
    } else if (key == "SIZE" || key == "TYPE" || key == "COUNT") {
      if (n_fields < 0) return Invalid(kFmt, absl::StrCat(Av(key), " comes before FIELDS"));
      if (static_cast<int64_t>(t.size()) - 1 != n_fields) {
        return Invalid(kFmt, absl::StrCat(Av(key), " has ", t.size() - 1,
                                          " entries but FIELDS has ", n_fields));
      }
      if (key == "SIZE") {
        if (!sizes.empty()) return Invalid(kFmt, "SIZE given twice");
        for (size_t i = 1; i < t.size(); ++i) {
          int64_t s = 0;
          if (!ParseCount(t[i], 8, &s) || (s != 1 && s != 2 && s != 4 && s != 8)) {
            return Invalid(kFmt, absl::StrCat("SIZE '", Av(t[i]), "' is not 1, 2, 4 or 8"));
          }
          sizes.push_back(s);
        }
      } else if (key == "TYPE") {
        if (sizes.empty()) return Invalid(kFmt, "TYPE comes before SIZE");
        if (!types.empty()) return Invalid(kFmt, "TYPE given twice");
        for (size_t i = 1; i < t.size(); ++i) {
          const char c = t[i].size() == 1 ? t[i][0] : '?';
          const int64_t s = sizes[i - 1];
          const bool ok = ((c == 'F' || c == 'f') && (s == 4 || s == 8)) || c == 'I' || c == 'i' ||
                          c == 'U' || c == 'u' || ((c == 'B' || c == 'b') && s == 1);
          if (!ok) {
            return Invalid(kFmt, absl::StrCat("TYPE '", Av(t[i]), "' with SIZE ", s,
                                              " is not a valid field type"));
          }
          types.push_back(c);
        }
      } else {
        if (types.empty()) return Invalid(kFmt, "COUNT comes before TYPE");
        if (!counts.empty()) return Invalid(kFmt, "COUNT given twice");
        for (size_t i = 1; i < t.size(); ++i) {
          int64_t c = 0;
          if (!ParseCount(t[i], kMaxPcdFieldCount, &c) || c < 1) {
            return Invalid(kFmt, absl::StrCat("COUNT '", Av(t[i]), "' is not between 1 and ",
                                              kMaxPcdFieldCount));
          }
          counts.push_back(c);
        }
      }
    } else if (key == "WIDTH" || key == "HEIGHT") {
      int64_t& v = key == "WIDTH" ? width : height;
      if (v >= 0) return Invalid(kFmt, absl::StrCat(Av(key), " given twice"));
      if (t.size() != 2 || !ParseCount(t[1], std::numeric_limits<int32_t>::max(), &v)) {
        return Invalid(kFmt, absl::StrCat(Av(key), " must be one non-negative integer < 2^31"));
      }
    } else if (key == "VIEWPOINT") {
      if (t.size() != 8) return Invalid(kFmt, "VIEWPOINT needs 7 values (tx ty tz qw qx qy qz)");
    } else if (key == "POINTS") {
      if (points >= 0) return Invalid(kFmt, "POINTS given twice");
      if (types.empty()) return Invalid(kFmt, "POINTS comes before SIZE and TYPE");
      if (t.size() != 2 || !ParseCount(t[1], std::numeric_limits<int32_t>::max(), &points)) {
        return Invalid(kFmt, "POINTS must be one non-negative integer < 2^31");
      }
    } else if (key == "DATA") {
      if (t.size() != 2)
        return Invalid(kFmt, "DATA must read 'DATA ascii|binary|binary_compressed'");
      if (t[1] == "ascii") {
        data = Data::kAscii;
      } else if (t[1] == "binary") {
        data = Data::kBinary;
      } else if (t[1] == "binary_compressed") {
        data = Data::kCompressed;
      } else {
        return Invalid(kFmt, absl::StrCat("unknown DATA type '", Av(t[1]), "'"));
      }
      if (next == std::string_view::npos) return Invalid(kFmt, "no data after the DATA line");
      data_start = next;
      break;
    } else if (IsPcdKeywordPrefix(key)) {
      return Invalid(kFmt, absl::StrCat("malformed header keyword '", Av(key), "'"));
    } else {
      return Invalid(kFmt, absl::StrCat("unknown header line starting '", Av(key),
                                        "' (truncated header or not PCD)"));
    }
  }
  if (data == Data::kNone) return Invalid(kFmt, "no DATA line in the first 64 KiB of the file");
  if (n_fields < 0 || sizes.empty() || types.empty()) {
    return Invalid(kFmt, "the header needs FIELDS, SIZE and TYPE");
  }
  if (points < 0) return Invalid(kFmt, "the header has no POINTS line");
  if (points == 0) return Invalid(kFmt, "POINTS is 0: no points to read");
  if (points > limits.max_points) {
    return Invalid(kFmt, absl::StrCat("the header claims ", points, " points; the limit is ",
                                      limits.max_points));
  }
  if (width < 0 && height >= 0) return Invalid(kFmt, "HEIGHT given without WIDTH");
  const int64_t w = width < 0 ? points : width;
  const int64_t h = height < 0 ? 1 : height;
  if (w * h != points) {
    return Invalid(kFmt,
                   absl::StrCat("WIDTH x HEIGHT (", w, " x ", h, ") differs from POINTS ", points));
  }
  if (counts.empty()) counts.assign(sizes.size(), 1);
  int64_t point_size = 0, values_per_point = 0;
  for (size_t i = 0; i < sizes.size(); ++i) {
    point_size += sizes[i] * counts[i];
    values_per_point += counts[i];
  }
  // PCL reads the line after DATA as one more header line; a keyword there would be obeyed.
  {
    size_t p = data_start;
    while (p != std::string_view::npos && p < bytes.size()) {
      size_t nx = 0;
      const std::string_view line = LineAt(bytes, p, &nx);
      p = nx;
      if (line.empty()) continue;
      const std::vector<std::string_view> t = Tokens(line);
      if (!t.empty() && IsPcdKeywordPrefix(t[0])) {
        return Invalid(kFmt, "a header keyword follows the DATA line");
      }
      break;
    }
  }
  const int64_t available = static_cast<int64_t>(bytes.size() - data_start);
  const int64_t total = points * point_size;  // < 2^31 * 2^23 * 1024: no overflow
  if (total > std::numeric_limits<uint32_t>::max()) {
    return Invalid(kFmt, absl::StrCat("the header claims ", total,
                                      " bytes of point data, more than PCL can index"));
  }
  switch (data) {
    case Data::kAscii: {
      const int64_t needed = 2 * points * values_per_point - 1;
      if (available < needed) {
        return Invalid(kFmt, absl::StrCat(points, " points of ", values_per_point,
                                          " values need at least ", needed, " bytes of ASCII; ",
                                          available, " are present (truncated?)"));
      }
      break;
    }
    case Data::kBinary:
      if (available != total) {
        return Invalid(kFmt, absl::StrCat(points, " points of ", point_size, " bytes need ", total,
                                          " bytes of binary data; ", available, " are present"));
      }
      break;
    case Data::kCompressed: {
      if (available < 8) return Invalid(kFmt, "binary_compressed data lacks its 8 size bytes");
      uint32_t sizes_le[2];
      std::memcpy(sizes_le, bytes.data() + data_start, 8);
      if constexpr (std::endian::native == std::endian::big) {
        for (uint32_t& v : sizes_le) v = __builtin_bswap32(v);
      }
      const int64_t compressed = sizes_le[0], uncompressed = sizes_le[1];
      if (compressed > available - 8) {
        return Invalid(kFmt, absl::StrCat("compressed size ", compressed, " exceeds the ",
                                          available - 8, " bytes present (truncated?)"));
      }
      if (uncompressed != total) {
        return Invalid(kFmt, absl::StrCat("uncompressed size ", uncompressed, " differs from ",
                                          points, " points x ", point_size, " bytes"));
      }
      // An LZF back-reference (at most 3 bytes) expands to at most 264 bytes.
      if (uncompressed > 88 * compressed + 264) {
        return Invalid(kFmt, absl::StrCat("uncompressed size ", uncompressed, " is impossible for ",
                                          compressed, " bytes of LZF data"));
      }
      break;
    }
    case Data::kNone:
      break;
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------------------------
// STL and OBJ: no counts in a header; bound the element count by a cheap line scan.

bool IsBinaryStl(std::string_view bytes, int64_t* triangles) {
  if (bytes.size() < 84) return false;
  uint32_t n = 0;
  std::memcpy(&n, bytes.data() + 80, 4);
  if constexpr (std::endian::native == std::endian::big) n = __builtin_bswap32(n);
  *triangles = n;
  return 84 + 50 * static_cast<uint64_t>(n) == bytes.size();
}

// Counts lines whose first token is `a` or `b`.
void CountLeadingTokens(std::string_view bytes, std::string_view a, std::string_view b,
                        int64_t* count_a, int64_t* count_b) {
  *count_a = *count_b = 0;
  size_t pos = 0;
  while (pos < bytes.size()) {
    size_t i = pos;
    while (i < bytes.size() && bytes[i] != '\n' && IsSpace(bytes[i])) ++i;
    size_t j = i;
    while (j < bytes.size() && !IsSpace(bytes[j])) ++j;
    const std::string_view tok = bytes.substr(i, j - i);
    if (tok == a) ++*count_a;
    if (!b.empty() && tok == b) ++*count_b;
    const size_t nl = bytes.find('\n', j);
    if (nl == std::string_view::npos) break;
    pos = nl + 1;
  }
}

absl::Status CheckStl(std::string_view bytes, const ShapeFileLimits& limits, bool* binary) {
  constexpr std::string_view kFmt = "STL";
  int64_t n = 0;
  if (IsBinaryStl(bytes, &n)) {
    *binary = true;
    if (n == 0) return Invalid(kFmt, "binary STL with 0 triangles");
    if (n > limits.max_faces) {
      return Invalid(kFmt, absl::StrCat("binary STL claims ", n, " triangles; the limit is ",
                                        limits.max_faces));
    }
    return absl::OkStatus();
  }
  *binary = false;
  size_t i = 0;
  while (i < bytes.size() && IsSpace(bytes[i])) ++i;
  if (bytes.substr(i, 5) != "solid") {
    if (bytes.size() >= 84) {
      return Invalid(kFmt, absl::StrCat("binary STL of ", n, " triangles needs ", 84 + 50 * n,
                                        " bytes, the file has ", bytes.size(),
                                        " (and it does not start with 'solid' as ASCII STL does)"));
    }
    return Invalid(kFmt, "neither binary (84 + 50 n bytes) nor ASCII ('solid ...')");
  }
  // VTK guesses ASCII vs binary from the content; keep ASCII files plain text so it agrees.
  for (unsigned char c : bytes) {
    if (c >= 0x7f || (c < 0x20 && !IsSpace(static_cast<char>(c)))) {
      return Invalid(kFmt, "ASCII STL contains non-text bytes");
    }
  }
  int64_t facets = 0, unused = 0;
  CountLeadingTokens(bytes, "facet", "", &facets, &unused);
  if (facets > limits.max_faces) {
    return Invalid(
        kFmt, absl::StrCat("ASCII STL has ", facets, " facets; the limit is ", limits.max_faces));
  }
  return absl::OkStatus();
}

absl::Status CheckObj(std::string_view bytes, const ShapeFileLimits& limits) {
  int64_t vertices = 0, faces = 0;
  CountLeadingTokens(bytes, "v", "f", &vertices, &faces);
  if (vertices == 0) return Invalid("OBJ", "no 'v' (vertex) lines");
  if (vertices > limits.max_points) {
    return Invalid("OBJ", absl::StrCat(vertices, " vertices; the limit is ", limits.max_points));
  }
  if (faces > limits.max_faces) {
    return Invalid("OBJ", absl::StrCat(faces, " faces; the limit is ", limits.max_faces));
  }
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------------------------
// The bytes as a private file for PCL, removed on every path.

class TempFile {
 public:
  // `zero_prefix` leading bytes are written as zeros (binary STL: VTK sniffs the 80-byte comment).
  static absl::StatusOr<std::unique_ptr<TempFile>> Create(std::string_view bytes,
                                                          size_t zero_prefix = 0) {
    const char* dir = std::getenv("TMPDIR");
    std::string path =
        absl::StrCat((dir != nullptr && *dir != '\0') ? dir : "/tmp", "/shape_input_XXXXXX");
    const int fd = mkstemp(path.data());
    if (fd < 0) {
      return absl::InternalError(
          absl::StrCat("cannot create a temp file in ", path, ": ", std::strerror(errno)));
    }
    auto file = std::unique_ptr<TempFile>(new TempFile(std::move(path)));
    const std::string zeros(std::min(zero_prefix, bytes.size()), '\0');
    const bool ok = WriteAll(fd, zeros) && WriteAll(fd, bytes.substr(zeros.size()));
    const int saved_errno = errno;
    if (close(fd) != 0 || !ok) {
      return absl::InternalError(absl::StrCat("cannot write the temp file ", file->path(), ": ",
                                              std::strerror(ok ? errno : saved_errno)));
    }
    return file;
  }
  ~TempFile() { unlink(path_.c_str()); }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  const std::string& path() const { return path_; }

 private:
  explicit TempFile(std::string path) : path_(std::move(path)) {}
  static bool WriteAll(int fd, std::string_view data) {
    while (!data.empty()) {
      const ssize_t n = write(fd, data.data(), data.size());
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return false;
      data.remove_prefix(static_cast<size_t>(n));
    }
    return true;
  }
  std::string path_;
};

// PCL and VTK print to stderr on every malformed file; the Status says what is wrong instead.
// Process-wide, set once.
void SilenceReaderConsoles() {
  static std::once_flag once;
  std::call_once(once, [] {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    vtkObject::GlobalWarningDisplayOff();
  });
}

// ---------------------------------------------------------------------------------------------
// PCLPointCloud2 → points. Never trusts width * height (PLY "camera" elements rewrite them): the
// point count is what the buffer holds.

struct FieldRef {
  uint32_t offset = 0;
  bool is_double = false;
};

absl::StatusOr<std::optional<FieldRef>> FindField(const pcl::PCLPointCloud2& cloud,
                                                  std::string_view name, std::string_view alt_name,
                                                  std::string_view format) {
  for (const pcl::PCLPointField& f : cloud.fields) {
    if (f.name != name && (alt_name.empty() || f.name != alt_name)) continue;
    if (f.count < 1) continue;
    if (f.datatype != pcl::PCLPointField::FLOAT32 && f.datatype != pcl::PCLPointField::FLOAT64) {
      return Invalid(format, absl::StrCat("field '", f.name, "' must be float or double"));
    }
    const uint32_t size = f.datatype == pcl::PCLPointField::FLOAT64 ? 8 : 4;
    if (static_cast<uint64_t>(f.offset) + size > cloud.point_step) {
      return Invalid(format, absl::StrCat("field '", f.name, "' lies outside the point record"));
    }
    return std::optional<FieldRef>(FieldRef{f.offset, size == 8});
  }
  return std::optional<FieldRef>();
}

double ReadField(const uint8_t* record, const FieldRef& f) {
  if (f.is_double) {
    double v;
    std::memcpy(&v, record + f.offset, sizeof(v));
    return v;
  }
  float v;
  std::memcpy(&v, record + f.offset, sizeof(v));
  return v;
}

struct RawPoints {
  std::vector<Eigen::Vector3d> xyz;      // file units
  std::vector<Eigen::Vector3d> normals;  // empty when the file has none
};

absl::StatusOr<RawPoints> ExtractPoints(const pcl::PCLPointCloud2& cloud, std::string_view format,
                                        int64_t max_points) {
  std::array<std::optional<FieldRef>, 3> xyz, nrm;
  static constexpr std::array<std::string_view, 3> kXyz = {"x", "y", "z"};
  static constexpr std::array<std::string_view, 3> kNormal = {"normal_x", "normal_y", "normal_z"};
  static constexpr std::array<std::string_view, 3> kShort = {"nx", "ny", "nz"};
  for (int i = 0; i < 3; ++i) {
    absl::StatusOr<std::optional<FieldRef>> f = FindField(cloud, kXyz[i], "", format);
    if (!f.ok()) return f.status();
    if (!f->has_value()) {
      return Invalid(format, absl::StrCat("the points have no '", Av(kXyz[i]), "' field"));
    }
    xyz[i] = **f;
    absl::StatusOr<std::optional<FieldRef>> n = FindField(cloud, kNormal[i], kShort[i], format);
    if (!n.ok()) return n.status();
    nrm[i] = *n;
  }
  const bool has_normals = nrm[0] && nrm[1] && nrm[2];
  const uint64_t step = cloud.point_step;
  const uint64_t n = step == 0 ? 0 : cloud.data.size() / step;
  if (static_cast<int64_t>(n) > max_points) {
    return Invalid(format, absl::StrCat(n, " points; the limit is ", max_points));
  }
  RawPoints out;
  out.xyz.reserve(n);
  if (has_normals) out.normals.reserve(n);
  for (uint64_t i = 0; i < n; ++i) {
    const uint8_t* rec = cloud.data.data() + i * step;
    out.xyz.emplace_back(ReadField(rec, *xyz[0]), ReadField(rec, *xyz[1]), ReadField(rec, *xyz[2]));
    if (has_normals) {
      out.normals.emplace_back(ReadField(rec, *nrm[0]), ReadField(rec, *nrm[1]),
                               ReadField(rec, *nrm[2]));
    }
  }
  return out;
}

bool AllFinite(const Eigen::Vector3d& v) { return v.allFinite(); }

// Unit normal, or nullopt for a zero or non-finite one; counts non-unit inputs.
std::optional<Eigen::Vector3f> UnitNormal(const Eigen::Vector3d& n, int64_t* normalised) {
  if (!AllFinite(n)) return std::nullopt;
  const double len = n.norm();
  if (!(len > 0.0) || !std::isfinite(len)) return std::nullopt;
  if (std::abs(len - 1.0) > kUnitTolerance) ++*normalised;
  return (n / len).cast<float>();
}

absl::Status Cancelled() { return absl::CancelledError("reading the shape file was cancelled"); }

absl::Status BuildPointCloud(const RawPoints& raw, double scale, std::string_view format,
                             const StopRequested& stop, ShapeFile* out) {
  const bool has_normals = !raw.normals.empty();
  out->summary.has_normals = has_normals;
  out->cloud.points.reserve(raw.xyz.size());
  if (has_normals) out->cloud.normals.reserve(raw.xyz.size());
  for (size_t i = 0; i < raw.xyz.size(); ++i) {
    if ((i & 0xffff) == 0 && stop && stop()) return Cancelled();
    const Eigen::Vector3d p = raw.xyz[i] * scale;
    if (!AllFinite(p) || raw.xyz[i].isZero(0.0) || !p.cast<float>().allFinite()) {
      ++out->summary.dropped_invalid;
      continue;
    }
    if (has_normals) {
      const std::optional<Eigen::Vector3f> n =
          UnitNormal(raw.normals[i], &out->summary.normals_normalised);
      if (!n) {
        ++out->summary.dropped_invalid;
        continue;
      }
      out->cloud.normals.push_back(*n);
    }
    out->cloud.points.push_back(p.cast<float>());
  }
  if (out->cloud.points.empty()) {
    return Invalid(format, absl::StrCat("no valid point among the ", raw.xyz.size(),
                                        " in the file (NaN, Inf, (0, 0, 0) or zero normals)"));
  }
  return absl::OkStatus();
}

struct Triangle {
  std::array<uint32_t, 3> v;
  Eigen::Vector3d normal;  // unit, oriented
  double area;
};

// Samples the surface (area-weighted, fixed seed) and appends the vertices the faces use. Face
// normals follow the winding, flipped where the file's own vertex normals disagree (those are the
// scanner's or modeller's intent; winding is often inconsistent in scans). Vertex normals are the
// file's (normalised) or else the area-weighted mean of the adjacent faces'.
absl::Status BuildMeshCloud(const RawPoints& raw, const std::vector<pcl::Vertices>& polygons,
                            double scale, int64_t samples, const StopRequested& stop,
                            std::string_view format, ShapeFile* out, bool* used_mesh) {
  *used_mesh = false;
  const size_t nv = raw.xyz.size();
  std::vector<Eigen::Vector3d> pts(nv);
  std::vector<char> valid(nv);
  for (size_t i = 0; i < nv; ++i) {
    pts[i] = raw.xyz[i] * scale;
    valid[i] = AllFinite(pts[i]) && pts[i].cast<float>().allFinite();
  }
  const bool file_normals = !raw.normals.empty();
  std::vector<Triangle> tris;
  int64_t dropped = 0;
  for (size_t f = 0; f < polygons.size(); ++f) {
    if ((f & 0xffff) == 0 && stop && stop()) return Cancelled();
    const auto& idx = polygons[f].vertices;
    if (idx.size() < 3) {
      ++dropped;
      continue;
    }
    // Fan triangulation: exact for the convex polygons files hold in practice.
    for (size_t k = 1; k + 1 < idx.size(); ++k) {
      const std::array<int64_t, 3> t = {static_cast<int64_t>(idx[0]), static_cast<int64_t>(idx[k]),
                                        static_cast<int64_t>(idx[k + 1])};
      bool ok = true;
      for (int64_t v : t) ok = ok && v >= 0 && v < static_cast<int64_t>(nv) && valid[v];
      if (!ok) {
        ++dropped;
        continue;
      }
      const Eigen::Vector3d cross = (pts[t[1]] - pts[t[0]]).cross(pts[t[2]] - pts[t[0]]);
      const double len = cross.norm();
      if (!(len > 0.0) || !std::isfinite(len)) {
        ++dropped;
        continue;
      }
      Triangle tri{
          {static_cast<uint32_t>(t[0]), static_cast<uint32_t>(t[1]), static_cast<uint32_t>(t[2])},
          cross / len,
          0.5 * len};
      if (file_normals) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        for (int64_t v : t) {
          if (AllFinite(raw.normals[v])) sum += raw.normals[v].normalized();
        }
        if (AllFinite(sum) && sum.dot(tri.normal) < 0) tri.normal = -tri.normal;
      }
      tris.push_back(tri);
    }
  }
  out->summary.dropped_invalid += dropped;
  if (tris.empty()) return absl::OkStatus();  // the caller falls back to the vertices
  *used_mesh = true;
  out->summary.has_normals = true;

  std::vector<double> cumulative(tris.size());
  double total = 0;
  for (size_t i = 0; i < tris.size(); ++i) cumulative[i] = (total += tris[i].area);
  if (!(total > 0) || !std::isfinite(total)) {
    return Invalid(format, "the mesh's surface area is not finite");
  }
  std::vector<Eigen::Vector3d> vertex_normal(nv, Eigen::Vector3d::Zero());
  // Any adjacent face's normal, for a vertex where opposite faces cancel out.
  std::vector<std::optional<Eigen::Vector3d>> some_face_normal(nv);
  for (const Triangle& t : tris) {
    for (uint32_t v : t.v) {
      vertex_normal[v] += t.area * t.normal;
      if (!some_face_normal[v]) some_face_normal[v] = t.normal;
    }
  }
  out->cloud.points.reserve(static_cast<size_t>(samples) + nv);
  out->cloud.normals.reserve(static_cast<size_t>(samples) + nv);
  std::mt19937 rng(kSampleSeed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int64_t s = 0; s < samples; ++s) {
    if ((s & 0xfff) == 0 && stop && stop()) return Cancelled();
    const double pick = unit(rng) * total;
    const size_t ti = std::min<size_t>(
        std::upper_bound(cumulative.begin(), cumulative.end(), pick) - cumulative.begin(),
        tris.size() - 1);
    const Triangle& t = tris[ti];
    // Uniform over the triangle: sqrt on the first variate (Osada et al. 2002).
    const double r1 = std::sqrt(unit(rng)), r2 = unit(rng);
    const Eigen::Vector3d p =
        (1 - r1) * pts[t.v[0]] + r1 * (1 - r2) * pts[t.v[1]] + r1 * r2 * pts[t.v[2]];
    out->cloud.points.push_back(p.cast<float>());
    out->cloud.normals.push_back(t.normal.cast<float>());
  }
  for (size_t v = 0; v < nv; ++v) {
    if (!some_face_normal[v]) continue;  // used by no valid face: not on the surface
    std::optional<Eigen::Vector3f> n;
    if (file_normals) n = UnitNormal(raw.normals[v], &out->summary.normals_normalised);
    if (!n) {
      const double len = vertex_normal[v].norm();
      n = (len > 0 ? Eigen::Vector3d(vertex_normal[v] / len) : *some_face_normal[v]).cast<float>();
    }
    out->cloud.points.push_back(pts[v].cast<float>());
    out->cloud.normals.push_back(*n);
  }
  return absl::OkStatus();
}

std::string_view FormatName(ShapeFileFormat format) {
  switch (format) {
    case ShapeFileFormat::kPly:
      return "PLY";
    case ShapeFileFormat::kObj:
      return "OBJ";
    case ShapeFileFormat::kStl:
      return "STL";
    case ShapeFileFormat::kPcd:
      return "PCD";
  }
  return "shape file";
}

uint32_t LoadLe32(const char* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  if constexpr (std::endian::native == std::endian::big) v = __builtin_bswap32(v);
  return v;
}

float LoadLeFloat(const char* p) { return std::bit_cast<float>(LoadLe32(p)); }

}  // namespace

absl::StatusOr<ShapeFile> ReadShapeFile(std::string_view bytes, ShapeFileFormat format,
                                        double metres_per_unit, const ShapeFileLimits& limits,
                                        const StopRequested& stop) {
  const std::string_view fmt = FormatName(format);
  if (!std::isfinite(metres_per_unit) || metres_per_unit <= 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("metres_per_unit is ", metres_per_unit,
                     "; it must be finite and positive (1 for metres, 0.001 for millimetres)"));
  }
  if (limits.max_points < 0 || limits.max_faces < 0 || limits.mesh_samples < 0) {
    return absl::InvalidArgumentError("shape file limits must not be negative");
  }
  if (bytes.empty()) return Invalid(fmt, "the file is empty");
  if (bytes.size() > kMaxFileBytes) {
    return Invalid(
        fmt, absl::StrCat("the file has ", bytes.size(), " bytes; the limit is ", kMaxFileBytes));
  }
  if (stop && stop()) return Cancelled();

  int64_t ply_faces = 0;
  bool binary_stl = false;
  absl::Status checked;
  switch (format) {
    case ShapeFileFormat::kPly:
      checked = CheckPlyHeader(bytes, limits, &ply_faces);
      break;
    case ShapeFileFormat::kPcd:
      checked = CheckPcdHeader(bytes, limits);
      break;
    case ShapeFileFormat::kStl:
      checked = CheckStl(bytes, limits, &binary_stl);
      break;
    case ShapeFileFormat::kObj:
      checked = CheckObj(bytes, limits);
      break;
  }
  if (!checked.ok()) return checked;

  absl::StatusOr<std::unique_ptr<TempFile>> file = TempFile::Create(bytes, binary_stl ? 80 : 0);
  if (!file.ok()) return file.status();
  SilenceReaderConsoles();

  pcl::PolygonMesh mesh;
  bool read_ok = false;
  try {
    const std::string& path = (*file)->path();
    switch (format) {
      case ShapeFileFormat::kPly: {
        pcl::PLYReader reader;
        read_ok = reader.read(path, mesh) >= 0;
        break;
      }
      case ShapeFileFormat::kPcd: {
        pcl::PCDReader reader;
        read_ok = reader.read(path, mesh.cloud) >= 0;
        break;
      }
      case ShapeFileFormat::kStl:
        read_ok = pcl::io::loadPolygonFileSTL(path, mesh) > 0;
        break;
      case ShapeFileFormat::kObj:
        read_ok = pcl::io::loadPolygonFileOBJ(path, mesh) > 0;
        break;
    }
  } catch (const std::exception& e) {
    return Invalid(fmt, absl::StrCat("unparsable file: ", e.what()));
  } catch (...) {
    return Invalid(fmt, "unparsable file");
  }
  file->reset();
  if (!read_ok) {
    return Invalid(fmt, "unparsable or truncated file (the reader rejected it)");
  }
  if (stop && stop()) return Cancelled();

  absl::StatusOr<RawPoints> raw = ExtractPoints(mesh.cloud, fmt, limits.max_points);
  if (!raw.ok()) return raw.status();
  if (static_cast<int64_t>(mesh.polygons.size()) > limits.max_faces) {
    return Invalid(fmt,
                   absl::StrCat(mesh.polygons.size(), " faces; the limit is ", limits.max_faces));
  }
  ShapeFile out;
  out.summary.points_read = static_cast<int64_t>(raw->xyz.size());
  out.summary.faces = static_cast<int64_t>(mesh.polygons.size());
  if (!mesh.polygons.empty()) {
    bool used_mesh = false;
    absl::Status s = BuildMeshCloud(*raw, mesh.polygons, metres_per_unit, limits.mesh_samples, stop,
                                    fmt, &out, &used_mesh);
    if (!s.ok()) return s;
    if (used_mesh) return out;
  }
  absl::Status s = BuildPointCloud(*raw, metres_per_unit, fmt, stop, &out);
  if (!s.ok()) return s;
  return out;
}

absl::StatusOr<OrientedCloud> CloudFromPacked(std::string_view xyz, std::string_view normals,
                                              std::string_view what, int64_t max_points,
                                              int64_t* dropped) {
  if (dropped != nullptr) *dropped = 0;
  if (xyz.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(Av(what), ".xyz is empty"));
  }
  if (xyz.size() % 12 != 0) {
    return absl::InvalidArgumentError(
        absl::StrCat(Av(what), ".xyz has ", xyz.size(),
                     " bytes; it must be a multiple of 12 (x, y, z float32)"));
  }
  const size_t n = xyz.size() / 12;
  if (static_cast<int64_t>(n) > max_points) {
    return absl::InvalidArgumentError(
        absl::StrCat(Av(what), " has ", n, " points; the limit is ", max_points));
  }
  if (!normals.empty() && normals.size() != xyz.size()) {
    return absl::InvalidArgumentError(absl::StrCat(Av(what), ".normals has ", normals.size(),
                                                   " bytes; it must be empty or ", xyz.size(),
                                                   " like xyz (one float32 triple per point)"));
  }
  OrientedCloud cloud;
  cloud.points.reserve(n);
  if (!normals.empty()) cloud.normals.reserve(n);
  int64_t zeros = 0;
  for (size_t i = 0; i < n; ++i) {
    const char* p = xyz.data() + 12 * i;
    const Eigen::Vector3f v(LoadLeFloat(p), LoadLeFloat(p + 4), LoadLeFloat(p + 8));
    if (!v.allFinite()) {
      return absl::InvalidArgumentError(
          absl::StrCat(Av(what), ".xyz point ", i, " is NaN or infinite"));
    }
    Eigen::Vector3f nv = Eigen::Vector3f::Zero();
    if (!normals.empty()) {
      const char* q = normals.data() + 12 * i;
      nv = Eigen::Vector3f(LoadLeFloat(q), LoadLeFloat(q + 4), LoadLeFloat(q + 8));
      if (!nv.allFinite()) {
        return absl::InvalidArgumentError(
            absl::StrCat(Av(what), ".normals entry ", i, " is NaN or infinite"));
      }
    }
    // (0, 0, 0) is "no measurement": dropped with its normal, whatever that normal holds.
    if (v.isZero(0.0f)) {
      ++zeros;
      continue;
    }
    if (!normals.empty()) {
      const float len = nv.norm();
      if (!(len > 0.0f) || !std::isfinite(len)) {
        return absl::InvalidArgumentError(absl::StrCat(Av(what), ".normals entry ", i,
                                                       " is zero; every normal needs a direction"));
      }
      cloud.normals.push_back(nv / len);
    }
    cloud.points.push_back(v);
  }
  if (dropped != nullptr) *dropped = zeros;
  if (cloud.points.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(Av(what), ": every one of the ", n, " points is (0, 0, 0) (no measurement)"));
  }
  return cloud;
}

absl::StatusOr<OrientedCloud> CloudFromDepth(const DepthImageView& depth, std::string_view what,
                                             int64_t max_pixels) {
  const absl::string_view w = Av(what);
  if (depth.width <= 0 || depth.height <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(w, ": depth image is ", depth.width, " x ",
                                                   depth.height, "; both must be positive"));
  }
  const int64_t pixels = int64_t{depth.width} * depth.height;  // < 2^62: ints are 32-bit
  if (pixels > max_pixels) {
    return absl::InvalidArgumentError(
        absl::StrCat(w, ": depth image has ", pixels, " pixels; the limit is ", max_pixels));
  }
  const bool is_float = depth.encoding == DepthEncoding::kFloat32Metres;
  const uint64_t bpp = is_float ? 4 : 2;
  const uint64_t row_bytes = static_cast<uint64_t>(depth.width) * bpp;
  const uint64_t stride = depth.stride == 0 ? row_bytes : depth.stride;
  if (stride < row_bytes) {
    return absl::InvalidArgumentError(absl::StrCat(
        w, ": stride ", depth.stride, " is less than width x ", bpp, " = ", row_bytes, " bytes"));
  }
  if (row_bytes > depth.data.size()) {
    return absl::InvalidArgumentError(absl::StrCat(w, ": depth data has ", depth.data.size(),
                                                   " bytes; one row needs ", row_bytes));
  }
  const uint64_t rows_before_last = static_cast<uint64_t>(depth.height) - 1;
  // stride * (height - 1) + row_bytes <= size, without overflow.
  if (rows_before_last > 0 && stride > (depth.data.size() - row_bytes) / rows_before_last) {
    return absl::InvalidArgumentError(absl::StrCat(
        w, ": depth data has ", depth.data.size(), " bytes; ", depth.height, " rows of stride ",
        stride, " need (height - 1) x stride + width x ", bpp, " bytes"));
  }
  for (double v : {depth.fx, depth.fy, depth.cx, depth.cy}) {
    if (!std::isfinite(v)) {
      return absl::InvalidArgumentError(absl::StrCat(w, ": intrinsics must be finite"));
    }
  }
  if (!(depth.fx > 0) || !(depth.fy > 0)) {
    return absl::InvalidArgumentError(absl::StrCat(
        w, ": focal lengths fx = ", depth.fx, ", fy = ", depth.fy, " must be positive (pixels)"));
  }
  OrientedCloud cloud;
  cloud.points.reserve(static_cast<size_t>(pixels));
  for (int v = 0; v < depth.height; ++v) {
    const char* row = depth.data.data() + stride * static_cast<uint64_t>(v);
    for (int u = 0; u < depth.width; ++u) {
      double z;
      if (is_float) {
        z = LoadLeFloat(row + 4 * static_cast<size_t>(u));
      } else {
        uint16_t mm;
        std::memcpy(&mm, row + 2 * static_cast<size_t>(u), 2);
        if constexpr (std::endian::native == std::endian::big) mm = __builtin_bswap16(mm);
        z = mm * 0.001;
      }
      if (!std::isfinite(z) || z <= 0) continue;
      cloud.points.emplace_back(static_cast<float>((u - depth.cx) * z / depth.fx),
                                static_cast<float>((v - depth.cy) * z / depth.fy),
                                static_cast<float>(z));
    }
  }
  if (cloud.points.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat(w, ": no pixel of the depth image holds a measurement (all zero or invalid)"));
  }
  return cloud;
}

absl::Status CheckMetricExtent(const OrientedCloud& cloud, std::string_view what,
                               double max_extent_m) {
  if (cloud.points.empty()) return absl::OkStatus();
  Eigen::Vector3f lo = cloud.points.front(), hi = cloud.points.front();
  for (const Eigen::Vector3f& p : cloud.points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d side = (hi - lo).cast<double>();
  if (side.maxCoeff() > max_extent_m) {
    return absl::InvalidArgumentError(absl::StrCat(
        Av(what), ": the bounding box is ", side.x(), " x ", side.y(), " x ", side.z(), " m, over ",
        max_extent_m, " m a side; this looks like millimetres sent as metres: scale by 0.001"));
  }
  return absl::OkStatus();
}

}  // namespace vision
