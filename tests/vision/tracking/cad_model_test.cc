#include "vision/tracking/cad_model.h"

#include <array>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "tests/test_data.h"

namespace vision {
namespace {

using Edges = std::vector<std::array<int, 2>>;

std::string ReadText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

// A unit cube's 8 points, then the given sections (counts included); no cylinder, no circle.
std::string Cube(const std::string& lines_block, const std::string& faces_block,
                 const std::string& tail = "0\n0\n") {
  return "V1\n8\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n" + lines_block +
         faces_block + tail;
}

constexpr char kCubeFacesFromPoints[] =
    "0\n"  // faces from lines
    "6\n4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 3 0 4 7\n";

// The same cube's faces built from its 12 lines, listed in a shuffled order within each face.
constexpr char kCubeLines[] = "12\n0 1\n1 2\n2 3\n3 0\n4 5\n5 6\n6 7\n7 4\n0 4\n1 5\n2 6\n3 7\n";
constexpr char kCubeFacesFromLines[] =
    "6\n4 3 2 1 0\n4 4 5 6 7\n4 0 9 4 8\n4 1 10 5 9\n4 2 11 6 10\n4 3 8 7 11\n"
    "0\n";  // faces from points

TEST(ParseCaoTest, ReadsTheTeaboxFiles) {
  for (const char* relative :
       {"tracking/teabox_blender/model/teabox.cao", "tracking/teabox_real/teabox.cao"}) {
    RECOG_REQUIRE_FILE(path, testdata::Shared(relative));
    const auto model = ParseCao(ReadText(path));
    ASSERT_TRUE(model.ok()) << relative << ": " << model.status();
    EXPECT_EQ(model->points.size(), 8u);
    EXPECT_EQ(model->faces.size(), 6u);
    EXPECT_TRUE(model->lines.empty());
    EXPECT_EQ(CadEdges(*model).size(), 12u);
    EXPECT_DOUBLE_EQ(model->points[2].x(), 0.165);
    EXPECT_DOUBLE_EQ(model->points[2].z(), -0.08);
    EXPECT_EQ(model->faces[1], (std::vector<int>{1, 6, 5, 2}));
  }
}

TEST(ParseCaoTest, ReadsTheCubeFile) {
  RECOG_REQUIRE_FILE(path, testdata::Shared("tracking/cube_real/cube.cao"));
  const auto model = ParseCao(ReadText(path));
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->points.size(), 8u);
  EXPECT_EQ(model->faces.size(), 6u);
  EXPECT_EQ(CadEdges(*model).size(), 12u);
}

// Every face normal (Newell) of a closed box points away from its centroid.
TEST(ParseCaoTest, TeaboxFacesPointOutwards) {
  RECOG_REQUIRE_FILE(path, testdata::Shared("tracking/teabox_blender/model/teabox.cao"));
  const auto model = ParseCao(ReadText(path));
  ASSERT_TRUE(model.ok()) << model.status();
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const auto& p : model->points) centre += p / model->points.size();
  for (const auto& face : model->faces) {
    Eigen::Vector3d normal = Eigen::Vector3d::Zero(), mid = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < face.size(); ++i) {
      normal += model->points[face[i]].cross(model->points[face[(i + 1) % face.size()]]);
      mid += model->points[face[i]] / face.size();
    }
    EXPECT_GT(normal.dot(mid - centre), 0);
  }
}

TEST(ParseCaoTest, EveryPrefixIsAnErrorOrAModel) {
  RECOG_REQUIRE_FILE(path, testdata::Shared("tracking/teabox_blender/model/teabox.cao"));
  const std::string text = ReadText(path);
  int valid = 0;
  for (size_t n = 0; n <= text.size(); ++n) {
    const auto model = ParseCao(std::string_view(text).substr(0, n));
    if (!model.ok()) {
      EXPECT_EQ(model.status().code(), absl::StatusCode::kInvalidArgument);
      continue;
    }
    ++valid;
    for (const auto& face : model->faces) {
      for (int i : face) EXPECT_LT(i, static_cast<int>(model->points.size()));
    }
  }
  EXPECT_GE(valid, 1);  // the whole file at least
}

TEST(ParseCaoTest, FacesFromLinesGiveTheSameEdgesAsFacesFromPoints) {
  const auto from_points = ParseCao(Cube("0\n", kCubeFacesFromPoints));
  const auto from_lines = ParseCao(Cube(kCubeLines, kCubeFacesFromLines));
  ASSERT_TRUE(from_points.ok()) << from_points.status();
  ASSERT_TRUE(from_lines.ok()) << from_lines.status();
  EXPECT_EQ(CadEdges(*from_lines), CadEdges(*from_points));
  EXPECT_EQ(CadEdges(*from_lines).size(), 12u);
  ASSERT_EQ(from_lines->faces.size(), 6u);
  EXPECT_TRUE(from_lines->lines.empty());  // every line is used by a face
  // The chain starts along the face's first line: line 3 is 3-0, so face 0 is 3 0 1 2.
  EXPECT_EQ(from_lines->faces[0], (std::vector<int>{3, 0, 1, 2}));
}

TEST(ParseCaoTest, KeepsFreeLinesAndDropsLinesOnFaces) {
  // Line 0-6 is a diagonal no face has; line 0-1 repeats a face edge.
  const auto model = ParseCao(Cube("2\n0 6\n1 0\n", kCubeFacesFromPoints));
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->lines, (Edges{{0, 6}}));
  EXPECT_EQ(CadEdges(*model).size(), 13u);
}

TEST(ParseCaoTest, AcceptsCommentsNamesAndOldFilesWithoutCylinders) {
  const std::string text =
      "# a model\nV1   # version\n\n3 # points\n0 0 0\n1 0 0 name=corner\n0 1 0\n"
      "1\n0 1 useLod=false name=base\n0\n1\n3 0 1 2 name=tri minPolygonAreaThreshold=10\n";
  const auto model = ParseCao(text);
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_EQ(model->faces.size(), 1u);
  EXPECT_TRUE(model->lines.empty());
}

absl::Status ParseStatus(const std::string& text) { return ParseCao(text).status(); }

void ExpectInvalid(const std::string& text, const std::string& words) {
  const absl::Status status = ParseStatus(text);
  EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument) << text;
  EXPECT_NE(std::string(status.message()).find(words), std::string::npos)
      << "'" << status.message() << "' lacks '" << words << "'";
}

TEST(ParseCaoTest, RefusesWhatTheTrackerDoesNotFollow) {
  ExpectInvalid(Cube("0\n", kCubeFacesFromPoints, "1\n0 6 0.05\n0\n"), "cylinders");
  ExpectInvalid("V1\n3\n0 0 0\n1 0 0\n0 1 0\n0\n0\n1\n3 0 1 2\n0\n1\n0.5 0 1 2\n", "circles");
  ExpectInvalid("V1\nload(\"other.cao\", t=[0;0;0])\n3\n0 0 0\n1 0 0\n0 1 0\n0\n0\n0\n", "load");
}

TEST(ParseCaoTest, RefusesHostileCounts) {
  ExpectInvalid("V1\n1000000000000\n0 0 0\n", "exceed");
  ExpectInvalid("V1\n-3\n0 0 0\n", "negative");
  ExpectInvalid("V1\n99999\n0 0 0\n", "bytes left");  // under the limit, more than the text holds
  ExpectInvalid("V1\n1e12\n", "number of points");
  ExpectInvalid("V1\n2\n0 0 0\n0 0 nan\n", "non-finite");
  ExpectInvalid("V1\n2\n0 0 0\n0 0 inf\n", "non-finite");
  ExpectInvalid("V1\n1\n0 0 0\n1\n0 7\n", "out of range");
  ExpectInvalid("V1\n1\n0 0 0\n1\n0 -1\n", "out of range");
  ExpectInvalid("V1\n3\n0 0 0\n1 0 0\n0 1 0\n0\n0\n1\n3 0 1 3\n", "out of range");
  ExpectInvalid("V1\n3\n0 0 0\n1 0 0\n0 1 0\n0\n0\n1\n2 0 1 # short\n", "at least 3");
  ExpectInvalid("V1\n3\n0 0 0\n1 0 0\n0 1 0\n0\n0\n1\n4 0 1 2\n", "needs 4 indices");
  ExpectInvalid("V1\n3\n0 0 0\n1 0 0\n0 1 0\n0\n0\n1\n2000000 0 1 2\n", "limit");
  ExpectInvalid("V1\n3\n0 0 0\n1 0 0\n2 0 0\n0\n0\n1\n3 0 1 2\n", "zero area");
  ExpectInvalid("V1\n3\n0 0 0\n1 0 0\n0 1 0\n0\n0\n1\n3 0 1 1\n", "twice");
  ExpectInvalid("V1\n3\n0 0 0\n1 0 0\n0 1 0\n0\n0\n1\n3 0 1 2 junk\n", "needs 3 indices");
  ExpectInvalid("V2\n", "V1");
  ExpectInvalid("", "V1");

  CaoLimits small;
  small.max_points = 2;
  EXPECT_FALSE(ParseCao("V1\n3\n0 0 0\n1 0 0\n0 1 0\n0\n0\n0\n", small).ok());
}

TEST(ParseCaoTest, RefusesLinesThatDoNotCloseAFace) {
  // Two triangles 0-1-2 and 3-4-5 given as one six-line face.
  const std::string points = "V1\n6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n1 0 1\n0 1 1\n";
  ExpectInvalid(points + "6\n0 1\n1 2\n2 0\n3 4\n4 5\n5 3\n1\n6 0 1 2 3 4 5\n0\n", "closed loop");
  // An open chain 0-1-2 with a stray line 3-4.
  ExpectInvalid(points + "3\n0 1\n1 2\n3 4\n1\n3 0 1 2\n0\n", "closed loop");
  ExpectInvalid(points + "1\n0 0\n0\n0\n", "itself");
}

// The unit cube of kCubeFacesFromPoints: face 0 (z = 0) faces -z, face 1 (z = 1) faces +z. A
// picture's corners top-left, top-right, bottom-right, bottom-left turn clockwise on the screen.
TEST(CheckPictureOnFaceTest, AcceptsTheOutsideAndNamesTheFaceSeenFromBehind) {
  const absl::StatusOr<CadModel> cube = ParseCao(Cube("0\n", kCubeFacesFromPoints));
  ASSERT_TRUE(cube.ok()) << cube.status();
  const std::array<Eigen::Vector2d, 4> picture = {
      Eigen::Vector2d(0, 0), Eigen::Vector2d(100, 0), Eigen::Vector2d(100, 80),
      Eigen::Vector2d(0, 80)};
  // Seen from z < 0 with x to the right, y runs down the picture: the outside of face 0.
  const std::array<Eigen::Vector3d, 4> bottom = {
      Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1, 1, 0),
      Eigen::Vector3d(0, 1, 0)};
  EXPECT_TRUE(CheckPictureOnFace(*cube, picture, bottom).ok());
  // The same corners at z = 1 are face 1's inside.
  std::array<Eigen::Vector3d, 4> top = bottom;
  for (Eigen::Vector3d& p : top) p.z() = 1;
  const absl::Status back = CheckPictureOnFace(*cube, picture, top);
  EXPECT_EQ(back.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(back.message().find("back of CAD face 1 (vertices 4 5 6 7)"), std::string::npos)
      << back.message();
  // Mirrored (x and y swapped), they are its outside.
  std::array<Eigen::Vector3d, 4> top_mirrored = top;
  for (Eigen::Vector3d& p : top_mirrored) std::swap(p.x(), p.y());
  EXPECT_TRUE(CheckPictureOnFace(*cube, picture, top_mirrored).ok());
  // A part of a face (a label on it) is on the face; the cube's middle is on none.
  std::array<Eigen::Vector3d, 4> label = bottom, middle = bottom;
  for (Eigen::Vector3d& p : label) p = Eigen::Vector3d(0.25 + 0.5 * p.x(), 0.25 + 0.5 * p.y(), 0);
  for (Eigen::Vector3d& p : middle) p.z() = 0.5;
  EXPECT_TRUE(CheckPictureOnFace(*cube, picture, label).ok());
  EXPECT_EQ(CheckPictureOnFace(*cube, picture, middle).code(), absl::StatusCode::kInvalidArgument);
  // A model of lines alone has no face to test.
  EXPECT_TRUE(CheckPictureOnFace(CadModel{cube->points, {}, {{0, 1}}}, picture, top).ok());
}

}  // namespace
}  // namespace vision
