// CalibrateHandEye through a loopback server: answers from poses and from pictures, and every bad
// input named.
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <grpcpp/client_context.h>

#include "bench/handeye_dataset.h"
#include "tests/server/test_server.h"
#include "tests/test_data.h"
#include "vision/calibration/station_files.h"

namespace {

namespace rv1 = recognition::v1;
using ::testing::HasSubstr;
using testing_server::PoseFromProto;
using testing_server::PoseToProto;

rv1::CalibrateHandEyeRequest PosesRequest(const bench::HandEyeSet& set) {
  rv1::CalibrateHandEyeRequest request;
  for (const vision::HandEyeStation& s : set.stations) {
    rv1::HandEyeStation& station = *request.add_stations();
    PoseToProto(s.base_from_gripper, *station.mutable_base_from_gripper());
    PoseToProto(s.camera_from_target, *station.mutable_camera_from_target());
  }
  return request;
}

class CalibrateHandEyeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<std::unique_ptr<testing_server::TestServer>> started =
        testing_server::TestServer::Start(testing_server::QuietOptions());
    ASSERT_TRUE(started.ok()) << started.status();
    server_ = *std::move(started);
    stub_ = server_->NewStub();
  }

  grpc::Status Call(const rv1::CalibrateHandEyeRequest& request,
                    rv1::CalibrateHandEyeResponse* response) {
    grpc::ClientContext context;
    return stub_->CalibrateHandEye(&context, request, response);
  }

  void ExpectInvalid(const rv1::CalibrateHandEyeRequest& request, const std::string& words) {
    rv1::CalibrateHandEyeResponse response;
    const grpc::Status status = Call(request, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
    EXPECT_THAT(status.error_message(), HasSubstr(words));
  }

  std::unique_ptr<testing_server::TestServer> server_;
  std::unique_ptr<rv1::Recognition::Stub> stub_;
};

TEST_F(CalibrateHandEyeTest, SolvesBothSetupsFromPoses) {
  for (vision::HandEyeSetup setup :
       {vision::HandEyeSetup::kEyeInHand, vision::HandEyeSetup::kEyeToHand}) {
    const bench::HandEyeSet set = bench::SyntheticRig(setup, 6, 21);
    rv1::CalibrateHandEyeRequest request = PosesRequest(set);
    const bool in_hand = setup == vision::HandEyeSetup::kEyeInHand;
    request.set_setup(in_hand ? rv1::HAND_EYE_SETUP_EYE_IN_HAND : rv1::HAND_EYE_SETUP_EYE_TO_HAND);
    request.set_method(rv1::HAND_EYE_METHOD_PARK);
    rv1::CalibrateHandEyeResponse response;
    const grpc::Status status = Call(request, &response);
    ASSERT_TRUE(status.ok()) << status.error_message();
    EXPECT_EQ(response.frame(), in_hand ? "gripper_from_camera" : "base_from_camera");
    EXPECT_LT((PoseFromProto(response.transform()).Matrix() - set.truth.Matrix()).norm(), 1e-9);
    EXPECT_LT((PoseFromProto(response.target()).Matrix() - set.target.Matrix()).norm(), 1e-9);
    EXPECT_EQ(response.stations_used(), 6u);
    ASSERT_EQ(response.stations_size(), 6);
    EXPECT_TRUE(response.stations(5).used());
  }
}

TEST_F(CalibrateHandEyeTest, NamesEveryBadInput) {
  const bench::HandEyeSet set = bench::SyntheticRig(vision::HandEyeSetup::kEyeInHand, 4, 22);
  const rv1::CalibrateHandEyeRequest good = PosesRequest(set);

  rv1::CalibrateHandEyeRequest r = good;
  r.mutable_stations()->RemoveLast();
  r.mutable_stations()->RemoveLast();
  ExpectInvalid(r, "3 to 1000 robot stations, got 2");

  r = good;
  r.mutable_stations(1)->clear_base_from_gripper();
  ExpectInvalid(r, "stations[1].base_from_gripper is required");

  r = good;
  r.mutable_stations(2)->mutable_camera_from_target()->set_rotation(0, 3.0);
  ExpectInvalid(r, "stations[2].camera_from_target.rotation is not a rotation");

  r = good;
  r.mutable_stations(3)->clear_camera_from_target();
  ExpectInvalid(r, "stations[3]: camera_from_target or image is required");

  r = good;
  *r.mutable_stations(0)->mutable_image()->mutable_encoded()->mutable_data() = "not a picture";
  ExpectInvalid(r, "target is required");
  r.mutable_target()->mutable_chessboard()->set_inner_columns(9);
  r.mutable_target()->mutable_chessboard()->set_inner_rows(6);
  r.mutable_target()->mutable_chessboard()->set_square_m(0.02);
  ExpectInvalid(r, "intrinsics are required");
  r.mutable_intrinsics()->set_fx(600);
  r.mutable_intrinsics()->set_fy(600);
  ExpectInvalid(r, "stations[0].image");
  r.mutable_target()->mutable_chessboard()->set_inner_rows(9);
  ExpectInvalid(r, "target: chessboard: a square board");

  r = good;  // every station the same pose: no motion at all
  for (int i = 1; i < r.stations_size(); ++i) *r.mutable_stations(i) = r.stations(0);
  ExpectInvalid(r, "degenerate motion");
}

// The real Franka eye-in-hand set through the service, pictures and all; a blank picture added as
// a ninth station is skipped, not fatal.
TEST_F(CalibrateHandEyeTest, FrankaPicturesGiveViSPsTransform) {
  RECOG_REQUIRE_FILE(dir, testdata::Shared("calib/handeye_eye_in_hand"));
  absl::StatusOr<std::vector<vision::StationFiles>> files = vision::FindStationFiles(dir, dir);
  ASSERT_TRUE(files.ok()) << files.status();
  rv1::CalibrateHandEyeRequest request;
  for (const vision::StationFiles& f : *files) {
    absl::StatusOr<vision::SE3> robot =
        vision::ParsePoseVectorFile(testing_server::ReadFile(f.pose.string()));
    ASSERT_TRUE(robot.ok()) << robot.status();
    rv1::HandEyeStation& station = *request.add_stations();
    PoseToProto(*robot, *station.mutable_base_from_gripper());
    *station.mutable_image()->mutable_encoded()->mutable_data() =
        testing_server::ReadFile(f.image.string());
  }
  rv1::HandEyeStation blank = request.stations(0);
  *blank.mutable_image()->mutable_encoded()->mutable_data() =
      testing_server::EncodePng(cv::Mat(480, 640, CV_8UC1, cv::Scalar(90)));
  *request.add_stations() = blank;
  request.mutable_target()->mutable_chessboard()->set_inner_columns(9);
  request.mutable_target()->mutable_chessboard()->set_inner_rows(6);
  request.mutable_target()->mutable_chessboard()->set_square_m(0.0236);
  // franka_camera.xml: no distortion.
  request.mutable_intrinsics()->set_fx(607.5931396484375);
  request.mutable_intrinsics()->set_fy(607.574951171875);
  request.mutable_intrinsics()->set_cx(323.46282958984375);
  request.mutable_intrinsics()->set_cy(243.25529479980469);

  rv1::CalibrateHandEyeResponse response;
  const grpc::Status status = Call(request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(response.stations_used(), 8u);
  EXPECT_FALSE(response.stations(8).used());
  EXPECT_THAT(response.stations(8).skipped_reason(), HasSubstr("no 9x6 chessboard"));
  absl::StatusOr<vision::SE3> reference =
      bench::LoadReferenceTransform(dir + "/reference_eMc_visp_doc.txt");
  ASSERT_TRUE(reference.ok()) << reference.status();
  const vision::SE3 answer = PoseFromProto(response.transform());
  EXPECT_LT(vision::RotationDistanceDeg(answer.rotation(), reference->rotation()), 0.1);
  EXPECT_LT((answer.translation() - reference->translation()).norm(), 0.001);
}

}  // namespace
