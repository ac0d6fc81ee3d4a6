#include "vision/calibration/station_files.h"

#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "tests/test_data.h"

namespace vision {
namespace {

using ::testing::HasSubstr;

constexpr char kPose[] =
    "rows: 6\ncols: 1\ndata: \n  - [0.335091]\n  - [-0.0321497]\n  - [0.30857]\n"
    "  - [-3.01226]\n  - [0.0236777]\n  - [-0.451343]\n";

TEST(ParsePoseVectorFile, ReadsViSPsPoseVector) {
  absl::StatusOr<SE3> pose = ParsePoseVectorFile(kPose);
  ASSERT_TRUE(pose.ok()) << pose.status();
  EXPECT_NEAR(pose->translation().x(), 0.335091, 1e-12);
  EXPECT_NEAR(pose->translation().z(), 0.30857, 1e-12);
  EXPECT_TRUE(LogSO3(pose->rotation()).isApprox(Eigen::Vector3d(-3.01226, 0.0236777, -0.451343),
                                                1e-9));
}

TEST(ParsePoseVectorFile, RefusesEveryTruncation) {
  const std::string text = kPose;
  // Only the whole text (with or without its last newline) holds six values.
  for (size_t n = 0; n + 1 < text.size(); ++n) {
    EXPECT_FALSE(ParsePoseVectorFile(text.substr(0, n)).ok()) << "prefix of " << n << " bytes";
  }
  EXPECT_TRUE(ParsePoseVectorFile(text.substr(0, text.size() - 1)).ok());
}

TEST(ParsePoseVectorFile, RefusesOtherShapesAndValues) {
  EXPECT_THAT(ParsePoseVectorFile("rows: 3\ncols: 1\ndata: [1, 2, 3]\n").status().message(),
              HasSubstr("6 x 1"));
  EXPECT_FALSE(ParsePoseVectorFile("rows: 6\ncols: 1\ndata: [1, 2, 3, 4, 5, nan]\n").ok());
  EXPECT_FALSE(ParsePoseVectorFile("rows: 6\ncols: 1\ndata: [1, 2, x, 4, 5, 6]\n").ok());
  EXPECT_FALSE(ParsePoseVectorFile(std::string(70000, ' ')).ok());
  EXPECT_TRUE(ParsePoseVectorFile("rows: 6\ncols: 1\ndata: [1, 2, 3, 0, 0, 0.5]\n").ok());
}

class StationFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("station_files_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  void Touch(const std::string& name) { std::ofstream(dir_ / name) << kPose; }
  std::filesystem::path dir_;
};

TEST_F(StationFilesTest, PairsPosesAndPicturesByNumber) {
  for (int n : {2, 1, 10}) {
    Touch("robot_rPe_" + std::to_string(n) + ".yaml");
    Touch("robot_image-" + std::to_string(n) + ".png");
  }
  Touch("notes.txt");
  absl::StatusOr<std::vector<StationFiles>> stations = FindStationFiles(dir_, dir_);
  ASSERT_TRUE(stations.ok()) << stations.status();
  ASSERT_EQ(stations->size(), 3u);
  EXPECT_EQ((*stations)[0].number, 1);
  EXPECT_EQ((*stations)[2].number, 10);
  EXPECT_EQ((*stations)[2].image.filename(), "robot_image-10.png");
}

TEST_F(StationFilesTest, NamesAPoseWithoutPicture) {
  Touch("robot_rPe_1.yaml");
  Touch("robot_rPe_2.yaml");
  Touch("robot_image-1.png");
  absl::StatusOr<std::vector<StationFiles>> stations = FindStationFiles(dir_, dir_);
  EXPECT_EQ(stations.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_THAT(stations.status().message(), HasSubstr("robot_rPe_2.yaml: no picture numbered 2"));
}

TEST_F(StationFilesTest, MissingFolderIsNotFound) {
  EXPECT_EQ(FindStationFiles(dir_ / "nope", dir_).status().code(), absl::StatusCode::kNotFound);
}

TEST(StationFiles, ReadsTheFrankaSet) {
  RECOG_REQUIRE_FILE(dir, testdata::Shared("calib/handeye_eye_in_hand"));
  absl::StatusOr<std::vector<StationFiles>> stations = FindStationFiles(dir, dir);
  ASSERT_TRUE(stations.ok()) << stations.status();
  EXPECT_EQ(stations->size(), 8u);
  EXPECT_EQ((*stations)[7].pose.filename(), "franka_pose_rPe_8.yaml");
}

}  // namespace
}  // namespace vision
