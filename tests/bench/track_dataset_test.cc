#include "bench/track_dataset.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <filesystem>
#include <fstream>
#include <string>

#include "tests/test_data.h"

namespace bench {
namespace {

namespace fs = std::filesystem;

constexpr char kTeaboxInit[] = R"(4                  # Number of points
0     0      0     # Point 0
0.165 0      0     # Point 3
0.165 0     -0.08  # Point 2
0.165 0.068 -0.08  # Point 5
)";

constexpr char kPose[] = R"(0.8191519975662231 0.5735763907432556 0.0 -0.00920269824564457
0.4055797755718231 -0.5792279243469238 -0.7071067690849304 -0.09348556399345398
-0.4055797755718231 0.5792279243469238 -0.7071067094802856 0.46118107438087463
0.0 0.0 0.0 1.0
)";

// A copy of teabox_blender without its depth images, to break one file at a time.
class TeaboxCopy {
 public:
  explicit TeaboxCopy(const fs::path& source)
      : dir_(fs::temp_directory_path() /
             ("track_dataset_test_" + std::to_string(::getpid()) + "_" +
              ::testing::UnitTest::GetInstance()->current_test_info()->name())) {
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    for (const char* part : {"color", "ground-truth", "model", "Camera_L.xml"}) {
      fs::copy(source / part, dir_ / part, fs::copy_options::recursive);
    }
  }
  ~TeaboxCopy() { fs::remove_all(dir_); }
  const fs::path& dir() const { return dir_; }

 private:
  fs::path dir_;
};

absl::Status LoadStatus(const fs::path& dir) { return LoadTrackDataset(dir.string()).status(); }

bool Mentions(const absl::Status& status, const std::string& text) {
  return std::string(status.message()).find(text) != std::string::npos;
}

TEST(TrackDatasetTest, LoadsTeaboxBlender) {
  RECOG_REQUIRE_FILE(camera, testdata::Shared("tracking/teabox_blender/Camera_L.xml"));
  const std::string dir = fs::path(camera).parent_path().string();
  auto dataset = LoadTrackDataset(dir);
  ASSERT_TRUE(dataset.ok()) << dataset.status();
  ASSERT_EQ(dataset->frame_paths.size(), 49u);
  ASSERT_EQ(dataset->gt_poses.size(), 49u);
  for (size_t i = 0; i < dataset->frame_numbers.size(); ++i) {
    EXPECT_EQ(dataset->frame_numbers[i], static_cast<int>(i) + 1);
  }
  EXPECT_EQ(fs::path(dataset->frame_paths[0]).filename(), "0001_L.jpg");
  EXPECT_EQ(fs::path(dataset->frame_paths[48]).filename(), "0049_L.jpg");
  EXPECT_DOUBLE_EQ(dataset->camera.fx(), 700);
  EXPECT_EQ(dataset->camera.width(), 640);
  EXPECT_EQ(dataset->model.points.size(), 8u);
  EXPECT_EQ(dataset->model.faces.size(), 6u);
  ASSERT_EQ(dataset->init_points.size(), 4u);
  // The init points are vertices 0, 3, 2, 5 (PROVENANCE.md).
  const int vertex[4] = {0, 3, 2, 5};
  for (int i = 0; i < 4; ++i) {
    EXPECT_LT((dataset->init_points[i] - dataset->model.points[vertex[i]]).norm(), 1e-12);
  }
  const vision::SE3& first = dataset->gt_poses.front();
  EXPECT_NEAR(first.translation().z(), 0.46118107438087463, 1e-12);
  EXPECT_LT((first.rotation().transpose() * first.rotation() - Eigen::Matrix3d::Identity()).norm(),
            1e-12);
  // The box is in front of the camera with its centre in the image at every pose (it leaves the
  // image partly in some frames).
  const Eigen::Vector3d centre(0.0825, 0.034, -0.04);
  for (const vision::SE3& pose : dataset->gt_poses) {
    for (const Eigen::Vector3d& p : dataset->model.points) EXPECT_GT((pose * p).z(), 0.2);
    const Eigen::Vector2d px = dataset->camera.Project(pose * centre);
    EXPECT_GT(px.x(), 0);
    EXPECT_LT(px.x(), 640);
    EXPECT_GT(px.y(), 0);
    EXPECT_LT(px.y(), 480);
  }
}

TEST(TrackDatasetTest, NamesTheMissingFile) {
  RECOG_REQUIRE_FILE(camera, testdata::Shared("tracking/teabox_blender/Camera_L.xml"));
  const fs::path source = fs::path(camera).parent_path();
  {
    TeaboxCopy copy(source);
    fs::remove(copy.dir() / "Camera_L.xml");
    const absl::Status status = LoadStatus(copy.dir());
    EXPECT_EQ(status.code(), absl::StatusCode::kNotFound);
    EXPECT_TRUE(Mentions(status, "Camera_L.xml")) << status;
  }
  {
    TeaboxCopy copy(source);
    fs::remove(copy.dir() / "model" / "teabox.init");
    const absl::Status status = LoadStatus(copy.dir());
    EXPECT_EQ(status.code(), absl::StatusCode::kNotFound);
    EXPECT_TRUE(Mentions(status, ".init")) << status;
  }
  {
    TeaboxCopy copy(source);
    fs::remove(copy.dir() / "model" / "teabox.cao");
    const absl::Status status = LoadStatus(copy.dir());
    EXPECT_EQ(status.code(), absl::StatusCode::kNotFound);
    EXPECT_TRUE(Mentions(status, ".cao")) << status;
  }
  {
    TeaboxCopy copy(source);
    fs::remove(copy.dir() / "ground-truth" / "Camera_L_0007.txt");
    const absl::Status status = LoadStatus(copy.dir());
    EXPECT_EQ(status.code(), absl::StatusCode::kNotFound);
    EXPECT_TRUE(Mentions(status, "Camera_L_0007.txt")) << status;
  }
  {
    TeaboxCopy copy(source);
    fs::remove_all(copy.dir() / "color");
    const absl::Status status = LoadStatus(copy.dir());
    EXPECT_EQ(status.code(), absl::StatusCode::kNotFound);
    EXPECT_TRUE(Mentions(status, "color")) << status;
  }
}

TEST(TrackDatasetTest, GroundTruthIsOptional) {
  RECOG_REQUIRE_FILE(camera, testdata::Shared("tracking/teabox_blender/Camera_L.xml"));
  TeaboxCopy copy(fs::path(camera).parent_path());
  fs::remove_all(copy.dir() / "ground-truth");
  auto dataset = LoadTrackDataset(copy.dir().string());
  ASSERT_TRUE(dataset.ok()) << dataset.status();
  EXPECT_EQ(dataset->frame_paths.size(), 49u);
  EXPECT_TRUE(dataset->gt_poses.empty());
}

TEST(TrackDatasetTest, RefusesAmbiguousFolders) {
  RECOG_REQUIRE_FILE(camera, testdata::Shared("tracking/teabox_blender/Camera_L.xml"));
  const fs::path source = fs::path(camera).parent_path();
  {
    TeaboxCopy copy(source);
    fs::copy(copy.dir() / "color" / "0003_L.jpg", copy.dir() / "color" / "0003_L.png");
    const absl::Status status = LoadStatus(copy.dir());
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_TRUE(Mentions(status, "numbered 3")) << status;
  }
  {
    TeaboxCopy copy(source);
    fs::copy(copy.dir() / "model" / "teabox.cao", copy.dir() / "model" / "other.cao");
    EXPECT_EQ(LoadStatus(copy.dir()).code(), absl::StatusCode::kInvalidArgument);
  }
  {
    TeaboxCopy copy(source);
    std::ofstream(copy.dir() / "ground-truth" / "Camera_L_0002.txt") << "1 0 0 0\n0 1 0 0\n";
    const absl::Status status = LoadStatus(copy.dir());
    EXPECT_EQ(status.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_TRUE(Mentions(status, "Camera_L_0002.txt")) << status;
  }
}

TEST(TrackDatasetTest, ParsesPoseText) {
  auto pose = ParsePoseText(kPose);
  ASSERT_TRUE(pose.ok()) << pose.status();
  EXPECT_NEAR(pose->translation().x(), -0.00920269824564457, 1e-15);
  EXPECT_NEAR(pose->rotation()(1, 2), -0.70710677, 1e-6);
  EXPECT_NEAR(pose->rotation().determinant(), 1, 1e-12);

  EXPECT_FALSE(ParsePoseText(std::string(kPose) + " 1").ok());
  std::string nan = kPose;
  nan.replace(nan.find("0.0 -0.0092"), 3, "nan");
  EXPECT_FALSE(ParsePoseText(nan).ok());
  EXPECT_FALSE(ParsePoseText("2 0 0 0  0 2 0 0  0 0 2 0  0 0 0 1").ok());   // scaled
  EXPECT_FALSE(ParsePoseText("1 0 0 0  0 1 0 0  0 0 -1 0  0 0 0 1").ok());  // reflection
  EXPECT_FALSE(ParsePoseText("1 0 0 0  0 1 0 0  0 0 1 0  0 0 1 1").ok());   // last row
  EXPECT_FALSE(ParsePoseText("1 0 0 0  0 1 0 0  0 0 1 0  0 0 0 1x").ok());
}

TEST(TrackDatasetTest, EveryPosePrefixIsAnErrorOrValid) {
  const std::string text = kPose;
  for (size_t n = 0; n <= text.size(); ++n) {
    auto pose = ParsePoseText(std::string_view(text).substr(0, n));
    if (pose.ok()) {
      EXPECT_NEAR(pose->rotation().determinant(), 1, 1e-9) << n;
    }
  }
}

TEST(TrackDatasetTest, ParsesInitPoints) {
  auto points = ParseInitPoints(kTeaboxInit);
  ASSERT_TRUE(points.ok()) << points.status();
  ASSERT_EQ(points->size(), 4u);
  EXPECT_EQ((*points)[3], Eigen::Vector3d(0.165, 0.068, -0.08));

  const std::string text = kTeaboxInit;
  for (size_t n = 0; n <= text.size(); ++n) {
    auto prefix = ParseInitPoints(std::string_view(text).substr(0, n));
    // A prefix that parses holds all four points (its last number may be cut short).
    if (prefix.ok()) {
      EXPECT_EQ(prefix->size(), 4u) << n;
    }
  }
}

TEST(TrackDatasetTest, RefusesHostileInitCounts) {
  for (const char* text :
       {"1000000\n0 0 0\n", "-1\n0 0 0\n", "0\n", "4.5\n0 0 0\n", "99999999999999999999\n0 0 0\n",
        "2\n0 0 0\n", "1\n0 0 0 0\n", "1\n0 nan 0\n", "1\n0 0 1e999\n", "", "# only a comment\n"}) {
    auto points = ParseInitPoints(text);
    EXPECT_FALSE(points.ok()) << text;
    EXPECT_EQ(points.status().code(), absl::StatusCode::kInvalidArgument) << text;
  }
  // A count the text could hold is read even with comments everywhere.
  auto ok = ParseInitPoints("# header\n1 # count\n 1 2 3 # the point\n# trailer\n");
  ASSERT_TRUE(ok.ok()) << ok.status();
  EXPECT_EQ(ok->front(), Eigen::Vector3d(1, 2, 3));
}

}  // namespace
}  // namespace bench
