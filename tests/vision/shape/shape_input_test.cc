#include "vision/shape/shape_input.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "tests/test_data.h"

namespace vision {
namespace {

using ::testing::HasSubstr;

// ---- Little file writers: every test file is built by hand, so its content is known exactly.

void PutF32(std::string* s, float v) {
  char b[4];
  std::memcpy(b, &v,
              4);  // the test machines are little-endian, like the formats
  s->append(b, 4);
}
void PutU32(std::string* s, uint32_t v) {
  char b[4];
  std::memcpy(b, &v, 4);
  s->append(b, 4);
}
void PutI32(std::string* s, int32_t v) { PutU32(s, static_cast<uint32_t>(v)); }

std::string PackFloats(const std::vector<float>& v) {
  std::string s;
  for (float f : v) PutF32(&s, f);
  return s;
}

// A point cloud with normals: two good points (one normal of length 2), a (0, 0, 0) point, a zero
// normal and a NaN coordinate.
std::string AsciiPlyCloud() {
  return "ply\n"
         "format ascii 1.0\n"
         "comment hand written\n"
         "element vertex 5\n"
         "property float x\nproperty float y\nproperty float z\n"
         "property float nx\nproperty float ny\nproperty float nz\n"
         "end_header\n"
         "1 2 3 0 0 2\n"
         "4 5 6 1 0 0\n"
         "0 0 0 0 0 1\n"
         "7 8 9 0 0 0\n"
         "nan 1 1 0 1 0\n";
}

// Two disjoint triangles, areas 0.5 (z = 0, wound +z) and 4.5 (z = 1, wound -z), plus a zero-area
// face and one with an out-of-range index. Vertex 0 is the origin: legal in a mesh.
std::string BinaryPlyMesh() {
  std::string s =
      "ply\n"
      "format binary_little_endian 1.0\n"
      "element vertex 6\n"
      "property float x\nproperty float y\nproperty float z\n"
      "element face 4\n"
      "property list uchar int vertex_indices\n"
      "end_header\n";
  for (float f :
       {0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f, 1.f, 3.f, 0.f, 1.f, 0.f, 3.f, 1.f}) {
    PutF32(&s, f);
  }
  const int32_t faces[4][3] = {{0, 1, 2}, {3, 5, 4}, {0, 1, 1}, {0, 1, 9}};
  for (const auto& f : faces) {
    s.push_back(3);
    for (int32_t i : f) PutI32(&s, i);
  }
  return s;
}

// One triangle wound +z whose vertex normals say -z: the file's normals win.
std::string AsciiPlyMeshWithNormals() {
  return "ply\nformat ascii 1.0\nelement vertex 3\n"
         "property float x\nproperty float y\nproperty float z\n"
         "property float nx\nproperty float ny\nproperty float nz\n"
         "element face 1\nproperty list uchar int vertex_indices\nend_header\n"
         "0 0 0 0 0 -1\n1 0 0 0 0 -1\n0 1 0 0 0 -2\n3 0 1 2\n";
}

std::string AsciiPcd() {
  return "# .PCD v0.7 - Point Cloud Data file format\n"
         "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
         "WIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n"
         "0.1 0.2 0.3\n0.4 0.5 0.6\nnan nan nan\n";
}

std::string BinaryPcdWithNormals() {
  std::string s =
      "# .PCD v0.7 - Point Cloud Data file format\n"
      "VERSION 0.7\nFIELDS x y z normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4\n"
      "TYPE F F F F F F\nCOUNT 1 1 1 1 1 1\nWIDTH 2\nHEIGHT 2\n"
      "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 4\nDATA binary\n";
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (float f : {1.f, 0.f, 0.f, 0.f, 0.f, 1.f,  //
                  0.f, 1.f, 0.f, 0.f, 3.f, 0.f,  // normal of length 3
                  nan, nan, nan, nan, nan, nan,  // organised cloud hole
                  0.f, 0.f, 1.f, 1.f, 0.f, 0.f}) {
    PutF32(&s, f);
  }
  return s;
}

// LZF as literal runs only (a control byte c < 32 copies c + 1 bytes): valid LZF, trivially.
std::string LzfLiterals(const std::string& raw) {
  std::string out;
  for (size_t i = 0; i < raw.size(); i += 32) {
    const size_t n = std::min<size_t>(32, raw.size() - i);
    out.push_back(static_cast<char>(n - 1));
    out.append(raw, i, n);
  }
  return out;
}

std::string CompressedPcd(uint32_t claimed_uncompressed = 0) {
  // binary_compressed stores each field contiguously: all x, then all y, then all z.
  const std::string soa = PackFloats({0.1f, 0.4f, 0.7f, 0.2f, 0.5f, 0.8f, 0.3f, 0.6f, 0.9f});
  const std::string lzf = LzfLiterals(soa);
  std::string s =
      "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F "
      "F F\nCOUNT 1 1 1\n"
      "WIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA "
      "binary_compressed\n";
  PutU32(&s, static_cast<uint32_t>(lzf.size()));
  PutU32(&s, claimed_uncompressed != 0 ? claimed_uncompressed : static_cast<uint32_t>(soa.size()));
  return s + lzf;
}

// The same two triangles as BinaryPlyMesh. The comment starts with "solid", which makes VTK's
// content sniffing take a binary file for ASCII unless the reader guards against it.
std::string BinaryStl() {
  std::string s = "solid but actually binary";
  s.resize(80, ' ');
  PutU32(&s, 2);
  const float tris[2][12] = {{0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0},
                             {0, 0, -1, 0, 0, 1, 0, 3, 1, 3, 0, 1}};
  for (const auto& t : tris) {
    for (float f : t) PutF32(&s, f);
    s.append(2, '\0');
  }
  return s;
}

std::string AsciiStl() {
  return "solid test\n"
         " facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n"
         "   vertex 0 1 0\n  endloop\n endfacet\n"
         " facet normal 0 0 -1\n  outer loop\n   vertex 0 0 1\n   vertex 0 3 "
         "1\n"
         "   vertex 3 0 1\n  endloop\n endfacet\n"
         "endsolid test\n";
}

// A unit quad (z = 0, wound +z) and a triangle of area 1 in the plane y = 0 (wound -y).
std::string Obj() {
  return "# hand written\n"
         "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 2\n"
         "f 1 2 3 4\nf 1 2 5\n";
}

absl::StatusOr<ShapeFile> Read(const std::string& bytes, ShapeFileFormat format, double scale = 1.0,
                               ShapeFileLimits limits = {}) {
  return ReadShapeFile(bytes, format, scale, limits);
}

bool IsUnit(const Eigen::Vector3f& n) { return std::abs(n.norm() - 1.0f) < 1e-5f; }

void ExpectPlausible(const ShapeFile& f) {
  ASSERT_FALSE(f.cloud.points.empty());
  for (const Eigen::Vector3f& p : f.cloud.points) ASSERT_TRUE(p.allFinite());
  if (!f.cloud.normals.empty()) {
    ASSERT_EQ(f.cloud.normals.size(), f.cloud.points.size());
    for (const Eigen::Vector3f& n : f.cloud.normals) ASSERT_TRUE(IsUnit(n)) << n.transpose();
  }
  EXPECT_EQ(f.summary.has_normals, !f.cloud.normals.empty());
}

// Every prefix must give OK with a plausible cloud or INVALID_ARGUMENT: never a crash or hang.
void CheckEveryPrefix(const std::string& bytes, ShapeFileFormat format) {
  ShapeFileLimits limits;
  limits.mesh_samples = 50;
  for (size_t n = 0; n <= bytes.size(); ++n) {
    SCOPED_TRACE(testing::Message() << "prefix of " << n << " / " << bytes.size() << " bytes");
    absl::StatusOr<ShapeFile> r = ReadShapeFile(bytes.substr(0, n), format, 1.0, limits);
    if (r.ok()) {
      ExpectPlausible(*r);
    } else {
      ASSERT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << r.status();
      ASSERT_FALSE(r.status().message().empty());
    }
  }
  absl::StatusOr<ShapeFile> whole = ReadShapeFile(bytes, format, 1.0, limits);
  ASSERT_TRUE(whole.ok()) << whole.status();
}

std::string Slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Largest distance between points, on every `step`-th point (O(n^2 / step^2)).
double Diameter(const std::vector<Eigen::Vector3f>& pts, size_t step) {
  double best = 0;
  for (size_t i = 0; i < pts.size(); i += step) {
    for (size_t j = i + step; j < pts.size(); j += step) {
      best = std::max(best, static_cast<double>((pts[i] - pts[j]).norm()));
    }
  }
  return best;
}

// ---- ReadShapeFile on hand-written files.

TEST(ReadShapeFileTest, AsciiPlyCloudNormalisesNormalsAndDropsInvalidPoints) {
  absl::StatusOr<ShapeFile> r = Read(AsciiPlyCloud(), ShapeFileFormat::kPly, 0.001);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->summary.points_read, 5);
  EXPECT_EQ(r->summary.faces, 0);
  EXPECT_EQ(r->summary.dropped_invalid, 3);  // (0, 0, 0), zero normal, NaN
  EXPECT_EQ(r->summary.normals_normalised, 1);
  EXPECT_TRUE(r->summary.has_normals);
  ASSERT_EQ(r->cloud.points.size(), 2u);
  EXPECT_TRUE(r->cloud.points[0].isApprox(Eigen::Vector3f(0.001f, 0.002f, 0.003f)));
  EXPECT_TRUE(r->cloud.normals[0].isApprox(Eigen::Vector3f(0, 0, 1)));
  EXPECT_TRUE(r->cloud.normals[1].isApprox(Eigen::Vector3f(1, 0, 0)));
}

TEST(ReadShapeFileTest, BinaryPlyMeshIsSampledByAreaWithWindingNormals) {
  ShapeFileLimits limits;
  limits.mesh_samples = 4000;
  absl::StatusOr<ShapeFile> r = Read(BinaryPlyMesh(), ShapeFileFormat::kPly, 1.0, limits);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->summary.points_read, 6);
  EXPECT_EQ(r->summary.faces, 4);
  EXPECT_EQ(r->summary.dropped_invalid, 2);  // zero area, index 9 of 6
  EXPECT_TRUE(r->summary.has_normals);
  ASSERT_EQ(r->cloud.points.size(),
            4000u + 6u);  // samples + the vertices the faces use
  int upper = 0;
  for (size_t i = 0; i < r->cloud.points.size(); ++i) {
    const Eigen::Vector3f& p = r->cloud.points[i];
    const Eigen::Vector3f& n = r->cloud.normals[i];
    ASSERT_TRUE(IsUnit(n));
    if (p.z() == 1.0f) {
      ASSERT_LE(p.x() + p.y(), 3.0f + 1e-5f);
      ASSERT_TRUE(n.isApprox(Eigen::Vector3f(0, 0, -1))) << n.transpose();
      if (i < 4000) ++upper;
    } else {
      ASSERT_EQ(p.z(), 0.0f);
      ASSERT_LE(p.x() + p.y(), 1.0f + 1e-5f);
      ASSERT_TRUE(n.isApprox(Eigen::Vector3f(0, 0, 1))) << n.transpose();
    }
    ASSERT_GE(p.x(), 0.0f);
    ASSERT_GE(p.y(), 0.0f);
  }
  EXPECT_NEAR(upper / 4000.0, 0.9, 0.02);  // area 4.5 of 5

  absl::StatusOr<ShapeFile> again = Read(BinaryPlyMesh(), ShapeFileFormat::kPly, 1.0, limits);
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->cloud.points, r->cloud.points);  // fixed seed: deterministic
}

TEST(ReadShapeFileTest, MeshFaceNormalsFollowTheFilesVertexNormals) {
  ShapeFileLimits limits;
  limits.mesh_samples = 100;
  absl::StatusOr<ShapeFile> r = Read(AsciiPlyMeshWithNormals(), ShapeFileFormat::kPly, 1.0, limits);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->cloud.points.size(), 103u);
  for (const Eigen::Vector3f& n : r->cloud.normals) {
    ASSERT_TRUE(n.isApprox(Eigen::Vector3f(0, 0, -1))) << n.transpose();
  }
  EXPECT_EQ(r->summary.normals_normalised, 1);
}

TEST(ReadShapeFileTest, MeshWithOnlyDegenerateFacesFallsBackToItsVertices) {
  std::string s =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float "
      "x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int "
      "vertex_indices\nend_header\n"
      "1 0 0\n2 0 0\n3 0 0\n3 0 1 2\n";  // collinear: zero area
  absl::StatusOr<ShapeFile> r = Read(s, ShapeFileFormat::kPly);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->cloud.points.size(), 3u);
  EXPECT_FALSE(r->summary.has_normals);
  EXPECT_EQ(r->summary.dropped_invalid, 1);
}

TEST(ReadShapeFileTest, AsciiPcd) {
  absl::StatusOr<ShapeFile> r = Read(AsciiPcd(), ShapeFileFormat::kPcd);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->summary.points_read, 3);
  EXPECT_EQ(r->summary.dropped_invalid, 1);
  EXPECT_FALSE(r->summary.has_normals);
  ASSERT_EQ(r->cloud.points.size(), 2u);
  EXPECT_TRUE(r->cloud.points[1].isApprox(Eigen::Vector3f(0.4f, 0.5f, 0.6f)));
}

TEST(ReadShapeFileTest, BinaryPcdWithNormals) {
  absl::StatusOr<ShapeFile> r = Read(BinaryPcdWithNormals(), ShapeFileFormat::kPcd, 2.0);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->summary.points_read, 4);
  EXPECT_EQ(r->summary.dropped_invalid, 1);
  EXPECT_EQ(r->summary.normals_normalised, 1);
  EXPECT_TRUE(r->summary.has_normals);
  ASSERT_EQ(r->cloud.points.size(), 3u);
  EXPECT_TRUE(r->cloud.points[0].isApprox(Eigen::Vector3f(2, 0, 0)));
  EXPECT_TRUE(r->cloud.normals[1].isApprox(Eigen::Vector3f(0, 1, 0)));
}

TEST(ReadShapeFileTest, BinaryCompressedPcd) {
  absl::StatusOr<ShapeFile> r = Read(CompressedPcd(), ShapeFileFormat::kPcd);
  ASSERT_TRUE(r.ok()) << r.status();
  ASSERT_EQ(r->cloud.points.size(), 3u);
  EXPECT_TRUE(r->cloud.points[2].isApprox(Eigen::Vector3f(0.7f, 0.8f, 0.9f)));
}

TEST(ReadShapeFileTest, BinaryStlEvenWhenItsCommentSaysSolid) {
  ShapeFileLimits limits;
  limits.mesh_samples = 500;
  absl::StatusOr<ShapeFile> r = Read(BinaryStl(), ShapeFileFormat::kStl, 1.0, limits);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->summary.faces, 2);
  EXPECT_TRUE(r->summary.has_normals);
  EXPECT_GE(r->cloud.points.size(),
            506u);  // VTK may or may not merge coincident vertices
  for (size_t i = 0; i < r->cloud.points.size(); ++i) {
    const float z = r->cloud.points[i].z();
    ASSERT_TRUE(z == 0.0f || z == 1.0f);
    ASSERT_FLOAT_EQ(r->cloud.normals[i].z(), z == 0.0f ? 1.0f : -1.0f);
  }
}

TEST(ReadShapeFileTest, AsciiStl) {
  ShapeFileLimits limits;
  limits.mesh_samples = 500;
  absl::StatusOr<ShapeFile> r = Read(AsciiStl(), ShapeFileFormat::kStl, 0.001, limits);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->summary.faces, 2);
  for (size_t i = 0; i < r->cloud.points.size(); ++i) {
    const float z = r->cloud.points[i].z();
    ASSERT_TRUE(z == 0.0f || z == 0.001f) << z;
    ASSERT_FLOAT_EQ(r->cloud.normals[i].z(), z == 0.0f ? 1.0f : -1.0f);
  }
}

TEST(ReadShapeFileTest, ObjQuadIsTriangulated) {
  ShapeFileLimits limits;
  limits.mesh_samples = 2000;
  absl::StatusOr<ShapeFile> r = Read(Obj(), ShapeFileFormat::kObj, 1.0, limits);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->summary.points_read, 5);
  EXPECT_EQ(r->summary.faces, 2);
  EXPECT_EQ(r->summary.dropped_invalid, 0);
  ASSERT_EQ(r->cloud.points.size(), 2005u);
  int in_quad = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3f& p = r->cloud.points[i];
    const Eigen::Vector3f& n = r->cloud.normals[i];
    if (p.z() == 0.0f && p.y() > 0.0f) {
      ++in_quad;
      ASSERT_TRUE(n.isApprox(Eigen::Vector3f(0, 0, 1)));
    } else {
      ASSERT_EQ(p.y(), 0.0f);
      ASSERT_TRUE(n.isApprox(Eigen::Vector3f(0, -1, 0)) || n.isApprox(Eigen::Vector3f(0, 0, 1)));
    }
  }
  EXPECT_NEAR(in_quad / 2000.0, 0.5, 0.05);  // equal areas
}

TEST(ReadShapeFileTest, ObjWithBadFaceIndexDropsThatFace) {
  absl::StatusOr<ShapeFile> r =
      Read("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 99\n", ShapeFileFormat::kObj);
  if (r.ok()) {
    ExpectPlausible(*r);
    for (const Eigen::Vector3f& p : r->cloud.points) ASSERT_EQ(p.z(), 0.0f);
  } else {
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  }
}

// ---- Truncation: every prefix of every format.

TEST(ReadShapeFileTruncationTest, AsciiPlyCloud) {
  CheckEveryPrefix(AsciiPlyCloud(), ShapeFileFormat::kPly);
}
TEST(ReadShapeFileTruncationTest, BinaryPlyMesh) {
  CheckEveryPrefix(BinaryPlyMesh(), ShapeFileFormat::kPly);
}
TEST(ReadShapeFileTruncationTest, AsciiPcd) { CheckEveryPrefix(AsciiPcd(), ShapeFileFormat::kPcd); }
TEST(ReadShapeFileTruncationTest, BinaryPcd) {
  CheckEveryPrefix(BinaryPcdWithNormals(), ShapeFileFormat::kPcd);
}
TEST(ReadShapeFileTruncationTest, CompressedPcd) {
  CheckEveryPrefix(CompressedPcd(), ShapeFileFormat::kPcd);
}
TEST(ReadShapeFileTruncationTest, BinaryStl) {
  CheckEveryPrefix(BinaryStl(), ShapeFileFormat::kStl);
}
TEST(ReadShapeFileTruncationTest, AsciiStl) { CheckEveryPrefix(AsciiStl(), ShapeFileFormat::kStl); }
TEST(ReadShapeFileTruncationTest, Obj) { CheckEveryPrefix(Obj(), ShapeFileFormat::kObj); }

// Random single-byte corruptions (fixed seed) of each file: same contract as truncation.
TEST(ReadShapeFileTruncationTest, CorruptedBytes) {
  const std::pair<std::string, ShapeFileFormat> files[] = {
      {AsciiPlyCloud(), ShapeFileFormat::kPly}, {BinaryPlyMesh(), ShapeFileFormat::kPly},
      {AsciiPcd(), ShapeFileFormat::kPcd},      {BinaryPcdWithNormals(), ShapeFileFormat::kPcd},
      {CompressedPcd(), ShapeFileFormat::kPcd}, {BinaryStl(), ShapeFileFormat::kStl},
      {AsciiStl(), ShapeFileFormat::kStl},      {Obj(), ShapeFileFormat::kObj}};
  ShapeFileLimits limits;
  limits.mesh_samples = 50;
  uint32_t state = 12345;
  auto next = [&state] { return state = state * 1664525u + 1013904223u; };
  for (const auto& [bytes, format] : files) {
    for (int trial = 0; trial < 150; ++trial) {
      std::string corrupt = bytes;
      corrupt[(next() >> 8) % corrupt.size()] = static_cast<char>(next() >> 24);
      absl::StatusOr<ShapeFile> r = ReadShapeFile(corrupt, format, 1.0, limits);
      if (r.ok()) {
        ExpectPlausible(*r);
      } else {
        ASSERT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument) << r.status();
      }
    }
  }
}

// ---- Hostile headers: rejected from the header alone, fast, with a message saying what.

void ExpectRejectedQuickly(const std::string& bytes, ShapeFileFormat format,
                           const std::string& message_part) {
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<ShapeFile> r = Read(bytes, format);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(r.status().message()), HasSubstr(message_part));
  EXPECT_LT(ms, 50.0);  // header checks only: no huge allocation, no scan of a
                        // claimed body
}

std::string PlyHeader(const std::string& format, const std::string& elements) {
  return "ply\nformat " + format + " 1.0\n" + elements + "end_header\n";
}
const char kXyz[] = "property float x\nproperty float y\nproperty float z\n";

TEST(ReadShapeFileHostileTest, PlyAbsurdCounts) {
  // 2^31 vertices in a 200-byte file.
  std::string s =
      PlyHeader("binary_little_endian", std::string("element vertex 2147483648\n") + kXyz);
  s.resize(200, '\0');
  ShapeFileLimits big;
  big.max_points = int64_t{1} << 40;
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<ShapeFile> r = ReadShapeFile(s, ShapeFileFormat::kPly, 1.0, big);
  const std::chrono::duration<double, std::milli> took = std::chrono::steady_clock::now() - start;
  EXPECT_LT(took.count(), 50.0);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("truncated"));

  ExpectRejectedQuickly(s, ShapeFileFormat::kPly, "limit is 5000000");
  ExpectRejectedQuickly(PlyHeader("ascii", std::string("element vertex 1000\n") + kXyz) + "1 2 3\n",
                        ShapeFileFormat::kPly, "need at least");
  ExpectRejectedQuickly(PlyHeader("ascii", std::string("element vertex -1\n") + kXyz),
                        ShapeFileFormat::kPly, "not a non-negative integer");
  ExpectRejectedQuickly(
      PlyHeader("ascii", std::string("element vertex 99999999999999999999999\n") + kXyz),
      ShapeFileFormat::kPly, "not a non-negative integer");
  ExpectRejectedQuickly(
      PlyHeader("binary_little_endian", std::string("element vertex 1\n") + kXyz +
                                            "element face 4000000000\n"
                                            "property list uchar int vertex_indices\n") +
          std::string(12, '\0'),
      ShapeFileFormat::kPly, "faces");
  ExpectRejectedQuickly(
      PlyHeader("ascii", std::string("element vertex 1\n") + kXyz + "element junk 100000000\n"),
      ShapeFileFormat::kPly, "no properties");
}

TEST(ReadShapeFileHostileTest, PlyConstructsPclWouldTrust) {
  ExpectRejectedQuickly(
      "ply\nformat ascii 1.0\nobj_info num_cols 100000\nobj_info num_rows "
      "100000\nelement vertex 1\n" +
          std::string(kXyz) + "end_header\n1 2 3\n",
      ShapeFileFormat::kPly, "num_cols");
  ExpectRejectedQuickly(PlyHeader("ascii", std::string("element vertex 1\n") + kXyz +
                                               "property list uint float extra\n") +
                            "1 2 3 1 4\n",
                        ShapeFileFormat::kPly, "list property");
  ExpectRejectedQuickly(PlyHeader("ascii", std::string("element vertex 1\n") + kXyz +
                                               "element range_grid 1\n"
                                               "property list uchar int vertex_indices\n") +
                            "1 2 3\n1 -1\n",
                        ShapeFileFormat::kPly, "range_grid");
  ExpectRejectedQuickly("ply\nformat ascii 1.0\nelement vertex 1\n" + std::string(kXyz),
                        ShapeFileFormat::kPly, "end_header");
  ExpectRejectedQuickly("plx\n", ShapeFileFormat::kPly, "ply");
  ExpectRejectedQuickly(
      PlyHeader("ascii", "element face 1\nproperty list uchar int v\n") + "3 0 1 2\n",
      ShapeFileFormat::kPly, "no 'element vertex'");
}

std::string PcdHeader(const std::string& body) {
  return "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n" + body;
}

TEST(ReadShapeFileHostileTest, PcdAbsurdCounts) {
  ShapeFileLimits big;
  big.max_points = int64_t{1} << 40;
  const std::string huge =
      PcdHeader("WIDTH 2147483647\nHEIGHT 1\nPOINTS 2147483647\nDATA binary\n");
  absl::StatusOr<ShapeFile> r =
      ReadShapeFile(huge + std::string(100, '\0'), ShapeFileFormat::kPcd, 1.0, big);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  ExpectRejectedQuickly(huge, ShapeFileFormat::kPcd, "limit is");
  ExpectRejectedQuickly(PcdHeader("WIDTH 1000\nHEIGHT 1\nPOINTS 1000\nDATA ascii\n") + "1 2 3\n",
                        ShapeFileFormat::kPcd, "at least");
  ExpectRejectedQuickly(PcdHeader("WIDTH 10\nHEIGHT 10\nPOINTS 1\nDATA ascii\n1 2 3\n"),
                        ShapeFileFormat::kPcd, "differs from POINTS");
  ExpectRejectedQuickly(
      PcdHeader("WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary\n") + std::string(13, '\0'),
      ShapeFileFormat::kPcd, "need 12 bytes");
  ExpectRejectedQuickly(PcdHeader("WIDTH 1\nHEIGHT 1\nPOINTS -1\nDATA ascii\n1 2 3\n"),
                        ShapeFileFormat::kPcd, "POINTS");
  ExpectRejectedQuickly(PcdHeader("WIDTH 1\nHEIGHT 1\nPOINTS 0\nDATA ascii\n"),
                        ShapeFileFormat::kPcd, "POINTS is 0");
  ExpectRejectedQuickly(
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F "
      "F\nCOUNT 1 1 2000000000\nWIDTH 1\nHEIGHT 1\n"
      "POINTS 1\nDATA ascii\n1 2 3\n",
      ShapeFileFormat::kPcd, "COUNT");
  ExpectRejectedQuickly(PcdHeader("WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\nPOINTS 99999999\n"),
                        ShapeFileFormat::kPcd, "follows the DATA line");
  ExpectRejectedQuickly(PcdHeader("WIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA\n"), ShapeFileFormat::kPcd,
                        "DATA");
  ExpectRejectedQuickly("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTSX 5\n",
                        ShapeFileFormat::kPcd, "malformed");
  ExpectRejectedQuickly("hello world\n", ShapeFileFormat::kPcd, "unknown header line");
}

TEST(ReadShapeFileHostileTest, PcdCompressedSizesMustAgree) {
  ExpectRejectedQuickly(CompressedPcd(0x7fffffff), ShapeFileFormat::kPcd, "uncompressed size");
  std::string s = CompressedPcd();
  const size_t words = s.find("binary_compressed\n") + 18;
  uint32_t huge = 0x7fffffff;
  std::memcpy(&s[words], &huge, 4);  // compressed size beyond the file
  ExpectRejectedQuickly(s, ShapeFileFormat::kPcd, "compressed size");
  // A claim LZF cannot meet: 10^6 points from a few bytes.
  std::string lie = PcdHeader("WIDTH 1000000\nHEIGHT 1\nPOINTS 1000000\nDATA binary_compressed\n");
  PutU32(&lie, 4);
  PutU32(&lie, 12000000);
  lie += std::string(4, '\0');
  ExpectRejectedQuickly(lie, ShapeFileFormat::kPcd, "impossible");
}

TEST(ReadShapeFileHostileTest, StlSizesAndLimits) {
  std::string s = BinaryStl();
  uint32_t n = 0xffffffff;
  std::memcpy(&s[80], &n, 4);
  ExpectRejectedQuickly(s, ShapeFileFormat::kStl, "bytes");
  ExpectRejectedQuickly(std::string(84, '\0'), ShapeFileFormat::kStl, "0 triangles");
  ExpectRejectedQuickly("not an stl", ShapeFileFormat::kStl, "neither binary");
  ShapeFileLimits small;
  small.max_faces = 1;
  absl::StatusOr<ShapeFile> r = ReadShapeFile(BinaryStl(), ShapeFileFormat::kStl, 1.0, small);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("limit is 1"));
  r = ReadShapeFile(AsciiStl(), ShapeFileFormat::kStl, 1.0, small);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("limit is 1"));
}

TEST(ReadShapeFileHostileTest, ObjLimitsAndGarbage) {
  ShapeFileLimits small;
  small.max_points = 4;
  absl::StatusOr<ShapeFile> r = ReadShapeFile(Obj(), ShapeFileFormat::kObj, 1.0, small);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("limit is 4"));
  ExpectRejectedQuickly("hello\n", ShapeFileFormat::kObj, "no 'v'");
  r = Read("v 1 2\nv nan x y\nf 1 2 3\n", ShapeFileFormat::kObj);
  if (!r.ok()) {
    EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  }
}

TEST(ReadShapeFileTest, RejectsBadArgumentsAndHonoursStop) {
  EXPECT_EQ(Read(AsciiPcd(), ShapeFileFormat::kPcd, 0.0).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Read(AsciiPcd(), ShapeFileFormat::kPcd, std::nan("")).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(Read("", ShapeFileFormat::kPly).status().code(), absl::StatusCode::kInvalidArgument);
  absl::StatusOr<ShapeFile> r =
      ReadShapeFile(AsciiPcd(), ShapeFileFormat::kPcd, 1.0, {}, [] { return true; });
  EXPECT_EQ(r.status().code(), absl::StatusCode::kCancelled);
  // Every point invalid.
  r = Read("ply\nformat ascii 1.0\nelement vertex 1\n" + std::string(kXyz) + "end_header\n0 0 0\n",
           ShapeFileFormat::kPly);
  ASSERT_FALSE(r.ok());
  EXPECT_THAT(std::string(r.status().message()), HasSubstr("no valid point"));
}

// ---- Real files.

TEST(ReadShapeFileRealTest, MianParasaurolophusInMillimetres) {
  RECOG_REQUIRE_FILE(path, testdata::Shared("3d/uwa_mian/models/parasaurolophus_6700.ply"));
  absl::StatusOr<ShapeFile> r = ReadShapeFile(Slurp(path), ShapeFileFormat::kPly, 0.001);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->summary.points_read, 6700);
  EXPECT_EQ(r->summary.faces, 9140);
  EXPECT_TRUE(r->summary.has_normals);
  EXPECT_GT(r->summary.normals_normalised, 6000);  // VCG area-weighted, not unit
  ExpectPlausible(*r);
  EXPECT_GT(r->cloud.points.size(), 40000u);
  EXPECT_LE(r->cloud.points.size(), 40000u + 6700u);
  // The vertices come last: the model's diameter is 312.8 mm.
  const std::vector<Eigen::Vector3f> vertices(r->cloud.points.begin() + 40000,
                                              r->cloud.points.end());
  EXPECT_NEAR(Diameter(vertices, 2), 0.3128, 0.005);
  EXPECT_TRUE(CheckMetricExtent(r->cloud, "model").ok());
}

TEST(ReadShapeFileRealTest, KinectPcdBinaryCompressed) {
  RECOG_REQUIRE_FILE(path, testdata::Shared("3d/pcl_kinect/milk.pcd"));
  absl::StatusOr<ShapeFile> r = ReadShapeFile(Slurp(path), ShapeFileFormat::kPcd, 1.0);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->summary.points_read, 13704);
  EXPECT_FALSE(r->summary.has_normals);
  ExpectPlausible(*r);
  EXPECT_EQ(static_cast<int64_t>(r->cloud.points.size()) + r->summary.dropped_invalid, 13704);
  const double d = Diameter(r->cloud.points, 20);
  EXPECT_GT(d, 0.05);
  EXPECT_LT(d, 1.0);
}

TEST(ReadShapeFileRealTest, KinectOrganisedSceneDropsHoles) {
  RECOG_REQUIRE_FILE(path, testdata::Shared("3d/pcl_kinect/milk_cartoon_all_small_clorox.pcd"));
  absl::StatusOr<ShapeFile> r = ReadShapeFile(Slurp(path), ShapeFileFormat::kPcd, 1.0);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->summary.points_read, 640 * 480);
  EXPECT_GT(r->summary.dropped_invalid, 0);
  ExpectPlausible(*r);
  EXPECT_TRUE(CheckMetricExtent(r->cloud, "scene").ok());
}

TEST(ReadShapeFileRealTest, OpencvBunnyIsAMesh) {
  RECOG_REQUIRE_FILE(path, "/usr/share/doc/opencv-doc/examples/viz/data/bunny.ply");
  absl::StatusOr<ShapeFile> r = ReadShapeFile(Slurp(path), ShapeFileFormat::kPly, 1.0);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_EQ(r->summary.points_read, 1889);
  EXPECT_EQ(r->summary.faces, 3851);
  EXPECT_TRUE(r->summary.has_normals);  // face normals of the sampled surface
  ExpectPlausible(*r);
  EXPECT_GT(r->cloud.points.size(), 40000u);
  const double d = Diameter(r->cloud.points, 40);
  EXPECT_GT(d, 0.1);
  EXPECT_LT(d, 0.4);
}

// ---- CloudFromPacked.

TEST(CloudFromPackedTest, ReadsPointsAndNormalsDroppingZeros) {
  const std::string xyz = PackFloats({1, 2, 3, 0, 0, 0, -4, 5.5f, 6});
  const std::string nrm = PackFloats({0, 0, 2, 0, 0, 0, 1, 0, 0});
  int64_t dropped = -1;
  absl::StatusOr<OrientedCloud> c = CloudFromPacked(xyz, nrm, "cloud", 10, &dropped);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(dropped, 1);
  ASSERT_EQ(c->points.size(), 2u);
  ASSERT_EQ(c->normals.size(), 2u);
  EXPECT_EQ(c->points[1], Eigen::Vector3f(-4, 5.5f, 6));
  EXPECT_TRUE(c->normals[0].isApprox(Eigen::Vector3f(0, 0, 1)));
  absl::StatusOr<OrientedCloud> no_normals = CloudFromPacked(xyz, "", "cloud", 10);
  ASSERT_TRUE(no_normals.ok());
  EXPECT_TRUE(no_normals->normals.empty());
}

TEST(CloudFromPackedTest, RejectsWhatTheWireGetsWrong) {
  auto message = [](const absl::StatusOr<OrientedCloud>& c) {
    EXPECT_EQ(c.status().code(), absl::StatusCode::kInvalidArgument);
    return std::string(c.status().message());
  };
  EXPECT_THAT(message(CloudFromPacked(std::string(25, '\0'), "", "cloud", 10)),
              HasSubstr("cloud.xyz has 25 bytes; it must be a multiple of 12"));
  EXPECT_THAT(message(CloudFromPacked("", "", "cloud", 10)), HasSubstr("empty"));
  const std::string xyz = PackFloats({1, 2, 3, 4, 5, 6});
  EXPECT_THAT(message(CloudFromPacked(xyz, PackFloats({0, 0, 1}), "cloud", 10)),
              HasSubstr("cloud.normals has 12 bytes"));
  EXPECT_THAT(message(CloudFromPacked(xyz, "", "cloud", 1)), HasSubstr("limit is 1"));
  EXPECT_THAT(message(CloudFromPacked(PackFloats({1, std::nanf(""), 3}), "", "cloud", 10)),
              HasSubstr("NaN"));
  EXPECT_THAT(message(CloudFromPacked(PackFloats({1, INFINITY, 3}), "", "cloud", 10)),
              HasSubstr("infinite"));
  EXPECT_THAT(message(CloudFromPacked(xyz, PackFloats({0, 0, 1, 0, 0, 0}), "cloud", 10)),
              HasSubstr("zero"));
  EXPECT_THAT(message(CloudFromPacked(PackFloats({0, 0, 0}), "", "cloud", 10)),
              HasSubstr("(0, 0, 0)"));
}

// ---- CloudFromDepth.

DepthImageView Camera() {
  DepthImageView d;
  d.fx = 500;
  d.fy = 520;
  d.cx = 31.5;
  d.cy = 23.5;
  return d;
}

TEST(CloudFromDepthTest, Uint16FrontoParallelPlaneWithPaddedRows) {
  const int w = 64, h = 48;
  const size_t stride = w * 2 + 6;
  std::string data(stride * (h - 1) + w * 2, '\0');
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const uint16_t mm = (u == 3 && v == 4) ? 0 : 1500;  // one hole
      std::memcpy(&data[v * stride + 2 * u], &mm, 2);
    }
  }
  DepthImageView d = Camera();
  d.width = w;
  d.height = h;
  d.stride = stride;
  d.data = data;
  absl::StatusOr<OrientedCloud> c = CloudFromDepth(d, "depth", w * h);
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_EQ(c->points.size(), static_cast<size_t>(w * h - 1));
  EXPECT_TRUE(c->normals.empty());
  for (const Eigen::Vector3f& p : c->points) ASSERT_FLOAT_EQ(p.z(), 1.5f);
  EXPECT_NEAR(c->points[0].x(), (0 - 31.5) * 1.5 / 500, 1e-6);
  EXPECT_NEAR(c->points[0].y(), (0 - 23.5) * 1.5 / 520, 1e-6);
}

TEST(CloudFromDepthTest, Float32TiltedPlaneBackProjectsOntoThePlane) {
  const int w = 40, h = 30;
  DepthImageView d = Camera();
  d.encoding = DepthEncoding::kFloat32Metres;
  d.width = w;
  d.height = h;
  // Plane n . p = dist; a ray p = z (x', y', 1) meets it at z = dist / (n . (x', y', 1)).
  const Eigen::Vector3d n = Eigen::Vector3d(0.2, -0.3, 1.0).normalized();
  const double dist = 2.0;
  std::string data;
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      const Eigen::Vector3d ray((u - d.cx) / d.fx, (v - d.cy) / d.fy, 1.0);
      float z = static_cast<float>(dist / n.dot(ray));
      if (u == 0 && v == 0) z = std::nanf("");
      if (u == 1 && v == 0) z = -1.0f;
      if (u == 2 && v == 0) z = INFINITY;
      PutF32(&data, z);
    }
  }
  d.data = data;
  absl::StatusOr<OrientedCloud> c = CloudFromDepth(d, "depth", w * h);
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_EQ(c->points.size(), static_cast<size_t>(w * h - 3));
  for (const Eigen::Vector3f& p : c->points) {
    ASSERT_NEAR(n.dot(p.cast<double>()), dist, 2e-6);
  }
}

TEST(CloudFromDepthTest, RejectsSizesThatDoNotFit) {
  auto code = [](const DepthImageView& d, int64_t max_pixels = 1 << 20) {
    return CloudFromDepth(d, "depth", max_pixels).status();
  };
  const std::string data(2 * 4 * 4, '\x01');
  DepthImageView d = Camera();
  d.width = 4;
  d.height = 4;
  d.data = data;
  ASSERT_TRUE(code(d).ok());
  DepthImageView bad = d;
  bad.stride = 7;
  EXPECT_THAT(std::string(code(bad).message()), HasSubstr("stride 7"));
  bad = d;
  bad.stride = std::numeric_limits<size_t>::max() / 2;  // stride * (h - 1) overflows 64 bits
  EXPECT_EQ(code(bad).code(), absl::StatusCode::kInvalidArgument);
  bad = d;
  bad.data = std::string_view(data).substr(0, 31);
  EXPECT_THAT(std::string(code(bad).message()), HasSubstr("31 bytes"));
  bad = d;
  bad.width = 1 << 30;
  bad.height = 1 << 30;
  EXPECT_THAT(std::string(code(bad).message()), HasSubstr("pixels; the limit"));
  bad = d;
  bad.fx = 0;
  EXPECT_THAT(std::string(code(bad).message()), HasSubstr("must be positive"));
  bad = d;
  bad.cy = std::nan("");
  EXPECT_THAT(std::string(code(bad).message()), HasSubstr("finite"));
  bad = d;
  bad.width = 0;
  EXPECT_EQ(code(bad).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(code(d, 15).message()), HasSubstr("16 pixels"));
  const std::string zeros(32, '\0');
  bad = d;
  bad.data = zeros;
  EXPECT_THAT(std::string(code(bad).message()), HasSubstr("no pixel"));
}

// ---- CheckMetricExtent.

TEST(CheckMetricExtentTest, FlagsMillimetresSentAsMetres) {
  OrientedCloud c;
  c.points = {{0, 0, 0}, {312.8f, 10, 5}};
  absl::Status s = CheckMetricExtent(c, "model 'dino'");
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(std::string(s.message()), HasSubstr("model 'dino'"));
  EXPECT_THAT(std::string(s.message()), HasSubstr("millimetres"));
  EXPECT_THAT(std::string(s.message()), HasSubstr("0.001"));
  c.points = {{0, 0, 0}, {0.3128f, 0.01f, 0.005f}};
  EXPECT_TRUE(CheckMetricExtent(c, "model").ok());
  EXPECT_TRUE(CheckMetricExtent(OrientedCloud{}, "empty").ok());
  c.points = {{0, 0, 0}, {0, 0, 6}};
  EXPECT_FALSE(CheckMetricExtent(c, "scene", 5.0).ok());
}

}  // namespace
}  // namespace vision
