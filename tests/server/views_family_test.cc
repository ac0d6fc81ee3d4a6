// Views models (Denzler et al.'s EM mixtures) through a loopback server: learned from posed
// rendered views, recognised and posed in a new view, every bad input named.
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <grpcpp/client_context.h>

#include "bench/views_scenes.h"
#include "tests/server/test_server.h"

namespace {

namespace rv1 = recognition::v1;
using ::testing::HasSubstr;
using testing_server::PoseToProto;

rv1::CameraIntrinsics Intrinsics(const vision::PinholeCamera& camera) {
  rv1::CameraIntrinsics k;
  k.set_fx(camera.fx());
  k.set_fy(camera.fy());
  k.set_cx(camera.cx());
  k.set_cy(camera.cy());
  return k;
}

class ViewsFamilyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<std::unique_ptr<testing_server::TestServer>> started =
        testing_server::TestServer::Start(testing_server::QuietOptions());
    ASSERT_TRUE(started.ok()) << started.status();
    server_ = *std::move(started);
    stub_ = server_->NewStub();
    object_ = bench::RandomViewsObject(15, 0.2, 41);
    camera_ = Intrinsics(bench::ViewsCamera(scene_));
  }

  rv1::LearnObjectRequest LearnRequest(int views) const {
    rv1::LearnObjectRequest request;
    request.set_name("blob");
    for (const bench::ViewsScene& s : bench::RenderViews(&object_, views, scene_, 42)) {
      rv1::PosedView& v = *request.mutable_views()->add_views();
      *v.mutable_image()->mutable_encoded()->mutable_data() = testing_server::EncodePng(s.image);
      PoseToProto(s.camera_from_object, *v.mutable_camera_from_object());
      *v.mutable_intrinsics() = camera_;
    }
    return request;
  }

  grpc::Status Learn(const rv1::LearnObjectRequest& request, rv1::LearnObjectResponse* response) {
    grpc::ClientContext context;
    return stub_->LearnObject(&context, request, response);
  }

  grpc::Status Recognize(const rv1::RecognizeRequest& request, rv1::RecognizeResponse* response) {
    grpc::ClientContext context;
    return stub_->Recognize(&context, request, response);
  }

  bench::ViewsSceneOptions scene_;
  bench::ViewsObject object_;
  rv1::CameraIntrinsics camera_;
  std::unique_ptr<testing_server::TestServer> server_;
  std::unique_ptr<rv1::Recognition::Stub> stub_;
};

TEST_F(ViewsFamilyTest, LearnsRecognisesAndPosesFromANewView) {
  rv1::LearnObjectResponse learned;
  grpc::Status status = Learn(LearnRequest(40), &learned);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(learned.model().kind(), rv1::MODEL_KIND_VIEWS_GMM);
  EXPECT_THAT(learned.model().summary(), HasSubstr("features=15"));
  // A planar object in the same catalogue: an image is searched for both kinds.
  rv1::LearnObjectResponse poster;
  ASSERT_TRUE(Learn(testing_server::PlanarLearnRequest(
                        "poster", testing_server::EncodePng(
                                      testing_server::TexturedImage(256, 256, 3))),
                    &poster)
                  .ok());

  const bench::ViewsScene seen = bench::RenderViews(&object_, 1, scene_, 43).front();
  rv1::RecognizeRequest request;
  *request.mutable_image()->mutable_encoded()->mutable_data() =
      testing_server::EncodePng(seen.image);
  *request.mutable_intrinsics() = camera_;
  rv1::RecognizeResponse response;
  status = Recognize(request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(response.detections_size(), 2);
  const rv1::Detection& found = response.detections(0);
  EXPECT_EQ(found.object().id(), learned.object().id());
  EXPECT_TRUE(found.present());
  EXPECT_GT(found.score(), 0.99);
  EXPECT_GE(found.outline_size(), 3);
  ASSERT_EQ(found.pose().rotation_size(), 9);
  Eigen::Matrix3d r;
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = found.pose().rotation(i);
  EXPECT_LT(vision::RotationDistanceDeg(r, seen.camera_from_object.rotation()), 2.0);
  EXPECT_EQ(response.detections(1).object().id(), poster.object().id());
  EXPECT_FALSE(response.detections(1).present());

  rv1::EstimatePoseRequest pose;
  pose.set_object_id(learned.object().id());
  *pose.mutable_image() = request.image();
  *pose.mutable_intrinsics() = camera_;
  rv1::EstimatePoseResponse posed;
  grpc::ClientContext context;
  status = stub_->EstimatePose(&context, pose, &posed);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_TRUE(posed.detection().present());
  ASSERT_EQ(posed.instances_size(), 1);
  EXPECT_NEAR(posed.detection().pose().translation(2), seen.camera_from_object.translation().z(),
              0.02);

  // Background only: absent.
  const bench::ViewsScene empty = bench::RenderViews(nullptr, 1, scene_, 44).front();
  *request.mutable_image()->mutable_encoded()->mutable_data() =
      testing_server::EncodePng(empty.image);
  request.add_object_ids(learned.object().id());
  status = Recognize(request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_EQ(response.detections_size(), 1);
  EXPECT_FALSE(response.detections(0).present());

  // Without intrinsics the views object cannot be searched: refused, not reported absent.
  request.clear_intrinsics();
  status = Recognize(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_THAT(status.error_message(), HasSubstr("intrinsics"));
}

TEST_F(ViewsFamilyTest, NamesEveryBadLearningInput) {
  auto expect_invalid = [&](const rv1::LearnObjectRequest& request, const std::string& words) {
    rv1::LearnObjectResponse response;
    const grpc::Status status = Learn(request, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
    EXPECT_THAT(status.error_message(), HasSubstr(words));
  };
  const rv1::LearnObjectRequest good = LearnRequest(4);
  rv1::LearnObjectRequest r = good;
  r.mutable_views()->mutable_views()->RemoveLast();
  r.mutable_views()->mutable_views()->RemoveLast();
  expect_invalid(r, "3 to 1000 posed views are needed, got 2");
  r = good;
  r.mutable_views()->mutable_views(1)->clear_intrinsics();
  expect_invalid(r, "views[1].intrinsics is required");
  r = good;
  r.mutable_views()->mutable_views(2)->mutable_camera_from_object()->set_rotation(0, 2.0);
  expect_invalid(r, "views[2].camera_from_object.rotation is not a rotation");
  r = good;
  *r.mutable_views()->mutable_views(3)->mutable_image()->mutable_encoded()->mutable_data() =
      testing_server::EncodePng(cv::Mat(480, 640, CV_8UC1, cv::Scalar(100)));
  expect_invalid(r, "view 3");
  r = good;
  r.mutable_views()->mutable_views(0)->clear_camera_from_object();
  expect_invalid(r, "views[0].camera_from_object is required");
}

}  // namespace
