// The recog binary, run as a child process against an in-process server.
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "bench/views_scenes.h"
#include "tests/server/test_server.h"
#include "tests/test_data.h"

namespace {

using google::protobuf::Struct;
using google::protobuf::Value;
using testing_server::TestServer;

struct Outcome {
  int exit_code = -1;
  std::string out;
  std::string err;
};

class RecogCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<std::unique_ptr<TestServer>> server =
        TestServer::Start(testing_server::QuietOptions());
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
    static std::atomic<int> counter{0};
    dir_ = std::filesystem::temp_directory_path() /
           ("recog-cli-test-" + std::to_string(getpid()) + "-" + std::to_string(counter++));
    std::filesystem::create_directories(dir_);
  }

  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(dir_, ignored);
  }

  // Runs `recog <args>` (a shell fragment) with the given environment prefix.
  Outcome Recog(const std::string& args, const std::string& env = "") {
    const std::string err_path = (dir_ / "stderr.txt").string();
    const std::string command =
        env + " " + RECOG_BIN_DIR "/recog " + args + " 2>'" + err_path + "'";
    Outcome run;
    FILE* pipe = popen(command.c_str(), "r");
    if (pipe == nullptr) return run;
    char buffer[4096];
    size_t n;
    while ((n = fread(buffer, 1, sizeof buffer, pipe)) > 0) run.out.append(buffer, n);
    const int status = pclose(pipe);
    run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    run.err = testing_server::ReadFile(err_path);
    return run;
  }

  std::string Server() const { return "--server " + server_->address(); }

  std::string WriteFile(const std::string& name, const std::string& bytes) {
    const std::string path = (dir_ / name).string();
    FILE* f = std::fopen(path.c_str(), "wb");
    std::fwrite(bytes.data(), 1, bytes.size(), f);
    std::fclose(f);
    return path;
  }

  static Struct ParseJson(const std::string& text) {
    Struct parsed;
    EXPECT_TRUE(google::protobuf::util::JsonStringToMessage(text, &parsed).ok()) << text;
    return parsed;
  }

  static bool Has(const Struct& s, const std::string& key) { return s.fields().contains(key); }

  std::unique_ptr<TestServer> server_;
  std::filesystem::path dir_;
};

TEST_F(RecogCliTest, BadUsageExitsTwo) {
  for (const std::string args :
       {"", "frobnicate", "--bogus list", "--deadline abc list", "--deadline -1 list", "--server",
        "learn", "learn --width-m 0.1 x.png", "learn --name a x.png",
        "learn --name a --width-m wide x.png", "recognize", "recognize --pipeline fast x.png",
        "get", "get 1 --name a", "delete", "delete 1 --version 0", "list extra", "health x",
        "learn --name a --mesh m.ply --width-m 0.1", "learn --name a --mesh m.xyz",
        "learn --name a --mesh m.ply --units inch", "learn --name a --units mm x.png",
        "recognize --cloud s.ply x.png", "recognize --cloud s.ply --pipeline paper",
        "recognize --cloud s.ply --annotate out.png", "recognize --units mm x.png", "pose",
        "pose --object-id 1", "pose --cloud s.ply", "pose --object-id 1 --cloud s.ply --version 0",
        "pose --object-id 1 --cloud s.ply --max-instances 0", "pose --object-id 1 x.png",
        "pose --object-id 1 --cloud s.ply --intrinsics k.xml",
        "pose --object-id 1 --intrinsics k.xml --annotate out.ply x.png",
        "pose --object-id 1 --intrinsics k.xml --units mm x.png", "track",
        "track --object-id 1 v.mp4", "track --intrinsics k.xml v.mp4",
        "track --object-id 1 --intrinsics k.xml", "track --object-id 1 --intrinsics k.xml a b",
        "track --object-id 1 --intrinsics k.xml --annotate out.png v.mp4",
        "track --object-id 1 --intrinsics k.xml --version 0 v.mp4",
        "learn --name a --width-m 0.1 --cad m.cao x.png",
        "learn --name a --width-m 0.1 --face 0,1,2,3 x.png",
        "learn --name a --mesh m.ply --cad m.cao --face 0,1,2,3"}) {
    const Outcome run = Recog(Server() + " " + args);
    EXPECT_EQ(run.exit_code, 2) << "recog " << args << "\n" << run.err;
    EXPECT_FALSE(run.err.empty()) << args;
    EXPECT_TRUE(run.out.empty()) << args;
  }
}

TEST_F(RecogCliTest, HelpExitsZero) {
  const Outcome run = Recog("help");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_NE(run.out.find("usage: recog"), std::string::npos);
  EXPECT_EQ(Recog("--help").exit_code, 0);
}

TEST_F(RecogCliTest, HealthSaysServing) {
  const Outcome text = Recog(Server() + " health");
  EXPECT_EQ(text.exit_code, 0) << text.err;
  EXPECT_EQ(text.out, "SERVING\n");
  const Outcome json = Recog(Server() + " --json health");
  EXPECT_EQ(json.exit_code, 0) << json.err;
  EXPECT_EQ(ParseJson(json.out).fields().at("status").string_value(), "SERVING");
}

TEST_F(RecogCliTest, CallErrorsNameTheCodeAndExitOne) {
  const Outcome missing = Recog(Server() + " get 424242");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("NOT_FOUND"), std::string::npos) << missing.err;
  EXPECT_EQ(missing.err.find('\n'), missing.err.size() - 1) << "one line: " << missing.err;

  const Outcome unreadable = Recog(Server() + " learn --name a --width-m 0.1 /nonexistent.png");
  EXPECT_EQ(unreadable.exit_code, 1);

  const Outcome corrupt =
      Recog(Server() + " learn --name a --width-m 0.1 " + WriteFile("bad.png", "xx"));
  EXPECT_EQ(corrupt.exit_code, 1);
  EXPECT_NE(corrupt.err.find("INVALID_ARGUMENT"), std::string::npos) << corrupt.err;

  const Outcome unreachable = Recog("--server 127.0.0.1:1 --deadline 5 list");
  EXPECT_EQ(unreachable.exit_code, 1);
  EXPECT_NE(unreachable.err.find("UNAVAILABLE"), std::string::npos) << unreachable.err;
}

TEST_F(RecogCliTest, JsonListHasContractKeys) {
  const std::string png = WriteFile(
      "poster.png", testing_server::EncodePng(testing_server::TexturedImage(256, 256, 3)));
  const Outcome learned = Recog(Server() + " --json learn --name poster --width-m 0.25 " + png);
  ASSERT_EQ(learned.exit_code, 0) << learned.err;
  const Struct learn = ParseJson(learned.out);
  ASSERT_TRUE(Has(learn, "object"));
  const Struct& ref = learn.fields().at("object").struct_value();
  EXPECT_EQ(ref.fields().at("name").string_value(), "poster");
  EXPECT_EQ(ref.fields().at("version").number_value(), 1);
  EXPECT_TRUE(Has(learn, "learn_ms"));
  EXPECT_TRUE(Has(learn.fields().at("model").struct_value(), "model_bytes"));

  // The environment names the server when --server is absent.
  const Outcome listed = Recog("--json list", "RECOG_SERVER=" + server_->address());
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  const Struct list = ParseJson(listed.out);
  ASSERT_TRUE(Has(list, "objects"));
  ASSERT_EQ(list.fields().at("objects").list_value().values_size(), 1);
  const Struct& object = list.fields().at("objects").list_value().values(0).struct_value();
  for (const char* key : {"id", "name", "kind", "created", "latest_version", "versions"}) {
    EXPECT_TRUE(Has(object, key)) << key << " in " << listed.out;
  }
  EXPECT_EQ(object.fields().at("kind").string_value(), "MODEL_KIND_PLANAR_ZERNIKE");

  const Outcome table = Recog(Server() + " list");
  EXPECT_EQ(table.exit_code, 0);
  EXPECT_NE(table.out.find("poster"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("planar_zernike"), std::string::npos) << table.out;
}

TEST_F(RecogCliTest, JsonRecognizeHasContractKeysAndAnnotates) {
  RECOG_REQUIRE_FILE(model, testdata::OpencvDoc("box.png"));
  RECOG_REQUIRE_FILE(scene, testdata::OpencvDoc("box_in_scene.png"));
  ASSERT_EQ(Recog(Server() + " learn --name box --width-m 0.12 " + model).exit_code, 0);
  const std::string annotated = (dir_ / "annotated.png").string();
  const Outcome run = Recog(Server() + " --json recognize --annotate " + annotated + " " + scene);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Struct response = ParseJson(run.out);
  ASSERT_TRUE(Has(response, "detections")) << run.out;
  ASSERT_TRUE(Has(response, "timings")) << run.out;
  ASSERT_GE(response.fields().at("detections").list_value().values_size(), 1);
  const Struct& d = response.fields().at("detections").list_value().values(0).struct_value();
  for (const char* key :
       {"object", "score", "present", "homography", "outline", "instance", "inliers", "matches"}) {
    EXPECT_TRUE(Has(d, key)) << key << " in " << run.out;
  }
  const Struct& ref = d.fields().at("object").struct_value();
  for (const char* key : {"id", "name", "version"}) EXPECT_TRUE(Has(ref, key)) << key;
  EXPECT_EQ(ref.fields().at("name").string_value(), "box");
  EXPECT_TRUE(d.fields().at("present").bool_value());
  EXPECT_EQ(d.fields().at("homography").list_value().values_size(), 9);
  EXPECT_EQ(d.fields().at("homography").list_value().values(8).kind_case(), Value::kNumberValue);

  const cv::Mat input = cv::imread(scene, cv::IMREAD_COLOR);
  const cv::Mat drawn = cv::imread(annotated, cv::IMREAD_COLOR);
  ASSERT_FALSE(drawn.empty()) << annotated;
  EXPECT_EQ(drawn.size(), input.size());
  EXPECT_GT(cv::norm(drawn, input, cv::NORM_L1), 0) << "nothing was drawn";

  const Outcome table = Recog(Server() + " recognize --object-id " +
                              ref.fields().at("id").string_value() + " " + scene);
  EXPECT_EQ(table.exit_code, 0) << table.err;
  EXPECT_NE(table.out.find("box"), std::string::npos);
  EXPECT_NE(table.out.find("yes"), std::string::npos) << table.out;
}

// The same picture learned under two names: both are present, with one score and one outline.
TEST_F(RecogCliTest, DuplicateModelsAreBothPresent) {
  RECOG_REQUIRE_FILE(model, testdata::OpencvDoc("box.png"));
  RECOG_REQUIRE_FILE(scene, testdata::OpencvDoc("box_in_scene.png"));
  ASSERT_EQ(Recog(Server() + " learn --name box --width-m 0.12 " + model).exit_code, 0);
  ASSERT_EQ(Recog(Server() + " learn --name box2 --width-m 0.12 " + model).exit_code, 0);
  const Outcome run = Recog(Server() + " --json recognize " + scene);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Struct response = ParseJson(run.out);
  const auto& detections = response.fields().at("detections").list_value().values();
  std::map<std::string, const Struct*> present;
  for (const Value& v : detections) {
    const Struct& d = v.struct_value();
    if (!d.fields().at("present").bool_value()) continue;
    present[d.fields().at("object").struct_value().fields().at("name").string_value()] = &d;
  }
  ASSERT_EQ(present.size(), 2u) << run.out;
  ASSERT_TRUE(present.contains("box") && present.contains("box2")) << run.out;
  EXPECT_EQ(present["box"]->fields().at("score").number_value(),
            present["box2"]->fields().at("score").number_value());
  EXPECT_EQ(present["box"]->fields().at("outline").DebugString(),
            present["box2"]->fields().at("outline").DebugString());
}

// The through-the-service case: learn the parasaurolophus mesh (millimetres) and find it
// in the full Mian rs1 scan with its pose, as JSON with the pose keys, and as an annotated PLY.
TEST_F(RecogCliTest, MianParasaurolophusThroughTheCli) {
  RECOG_REQUIRE_FILE(model, testdata::Shared("3d/uwa_mian/models/parasaurolophus_6700.ply"));
  RECOG_REQUIRE_FILE(truth, testdata::Shared("3d/uwa_mian/ground_truth/parasaurolophus-rs1.xf"));
  RECOG_REQUIRE_FILE(scene,
                     "/usr/share/doc/opencv-doc/examples/surface_matching/data/rs1_normals.ply");
  const Outcome learned =
      Recog(Server() + " learn --name parasaurolophus --mesh " + model + " --units mm");
  ASSERT_EQ(learned.exit_code, 0) << learned.err;
  EXPECT_NE(learned.out.find("diameter_m=0.31"), std::string::npos) << learned.out;
  const std::string annotated = (dir_ / "annotated.ply").string();
  const Outcome run = Recog(Server() + " --json recognize --cloud " + scene +
                            " --units mm --annotate " + annotated);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Struct response = ParseJson(run.out);
  const Struct& d =
      response.fields().at("detections").list_value().values(0).struct_value();
  EXPECT_TRUE(d.fields().at("present").bool_value()) << run.out;
  for (const char* key : {"object", "score", "present", "instance", "inliers", "matches", "pose"}) {
    EXPECT_TRUE(Has(d, key)) << key << " in " << run.out;
  }
  const Struct& pose = d.fields().at("pose").struct_value();
  ASSERT_EQ(pose.fields().at("rotation").list_value().values_size(), 9);
  ASSERT_EQ(pose.fields().at("translation").list_value().values_size(), 3);
  // The ground truth's translation (mm) against ours (m): the model origin is near its centre.
  std::FILE* f = std::fopen(truth.c_str(), "r");
  ASSERT_NE(f, nullptr);
  double t[16];
  for (double& x : t) ASSERT_EQ(std::fscanf(f, "%lf", &x), 1);
  std::fclose(f);
  for (int i = 0; i < 3; ++i) {
    const double got = pose.fields().at("translation").list_value().values(i).number_value();
    EXPECT_NEAR(got * 1000, t[4 * i + 3], 5.0) << "axis " << i;
  }
  const std::string ply = testing_server::ReadFile(annotated);
  EXPECT_EQ(ply.rfind("ply\nformat ascii 1.0\n", 0), 0u);
  EXPECT_NE(ply.find(" 230 25 75\n"), std::string::npos) << "no placed model points";

  const std::string id =
      d.fields().at("object").struct_value().fields().at("id").string_value();
  const Outcome table =
      Recog(Server() + " pose --object-id " + id + " --cloud " + scene + " --units mm");
  EXPECT_EQ(table.exit_code, 0) << table.err;
  EXPECT_NE(table.out.find("parasaurolophus"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("t = ("), std::string::npos) << table.out;
}

TEST_F(RecogCliTest, GetAndDelete) {
  const std::string png =
      WriteFile("mug.png", testing_server::EncodePng(testing_server::TexturedImage(256, 256, 4)));
  const Outcome learned = Recog(Server() + " --json learn --name mug --width-m 0.1 " + png);
  ASSERT_EQ(learned.exit_code, 0) << learned.err;
  const std::string id =
      ParseJson(learned.out).fields().at("object").struct_value().fields().at("id").string_value();
  ASSERT_EQ(Recog(Server() + " learn --object-id " + id + " --width-m 0.1 " + png).exit_code, 0);

  const Outcome got = Recog(Server() + " --json get --name mug");
  ASSERT_EQ(got.exit_code, 0) << got.err;
  const Struct object = ParseJson(got.out).fields().at("object").struct_value();
  EXPECT_EQ(object.fields().at("versions").list_value().values_size(), 2);

  const Outcome one = Recog(Server() + " --json delete " + id + " --version 1");
  ASSERT_EQ(one.exit_code, 0) << one.err;
  EXPECT_EQ(ParseJson(one.out).fields().at("deleted_versions").number_value(), 1);
  EXPECT_EQ(Recog(Server() + " delete " + id).exit_code, 0);
  EXPECT_EQ(Recog(Server() + " get " + id).exit_code, 1);
}

}  // namespace

namespace {

TEST_F(RecogCliTest, CalibrateHandEyeUsageAndContractKeys) {
  for (const std::string args :
       {"calibrate-handeye", "calibrate-handeye --poses p --images p",
        "calibrate-handeye --poses p --images p --intrinsics k.xml",
        "calibrate-handeye --poses p --images p --intrinsics k.xml --board 9x6",
        "calibrate-handeye --poses p --images p --intrinsics k.xml --board 9by6 --square 0.02",
        "calibrate-handeye --poses p --images p --intrinsics k.xml --board 9x6 --square 0.02 "
        "--apriltag 0.05",
        "calibrate-handeye --poses p --images p --intrinsics k.xml --apriltag big",
        "calibrate-handeye --poses p --images p --intrinsics k.xml --apriltag 0.05 --square 1",
        "calibrate-handeye --poses p --images p --intrinsics k.xml --board 9x6 --square 0.02 "
        "--method best",
        "calibrate-handeye --poses p --images p --intrinsics k.xml --board 9x6 --square 0.02 x"}) {
    const Outcome run = Recog(Server() + " " + args);
    EXPECT_EQ(run.exit_code, 2) << "recog " << args << "\n" << run.err;
    EXPECT_TRUE(run.out.empty()) << args;
  }

  RECOG_REQUIRE_FILE(dir, testdata::Shared("calib/handeye_eye_in_hand"));
  const Outcome run =
      Recog(Server() + " --json calibrate-handeye --poses " + dir + " --images " + dir +
            " --intrinsics " + dir + "/franka_camera.xml --board 9x6 --square 0.0236");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const Struct answer = ParseJson(run.out);
  for (const char* key : {"transform", "frame", "stations_used", "residual_rotation_deg",
                          "residual_translation_m"}) {
    EXPECT_TRUE(Has(answer, key)) << key << " in " << run.out;
  }
  const Struct& transform = answer.fields().at("transform").struct_value();
  EXPECT_EQ(transform.fields().at("rotation").list_value().values_size(), 9);
  ASSERT_EQ(transform.fields().at("translation").list_value().values_size(), 3);
  // ViSP's published eMc has t = (0.0577, -0.0339, -0.0423) m.
  EXPECT_NEAR(transform.fields().at("translation").list_value().values(0).number_value(), 0.0577,
              0.001);
  EXPECT_EQ(answer.fields().at("frame").string_value(), "gripper_from_camera");
  EXPECT_EQ(answer.fields().at("stations_used").number_value(), 8);

  const Outcome missing = Recog(Server() + " calibrate-handeye --poses " + dir + "/nope --images " +
                                dir + " --intrinsics " + dir +
                                "/franka_camera.xml --board 9x6 --square 0.0236");
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("NOT_FOUND"), std::string::npos) << missing.err;
}

TEST_F(RecogCliTest, TrackContourFollowsWhatMoves) {
  for (const std::string args : {"track --contour --object-id 1 v.mp4",
                                 "track --contour --intrinsics k.xml v.mp4", "track --contour"}) {
    const Outcome run = Recog(Server() + " " + args);
    EXPECT_EQ(run.exit_code, 2) << "recog " << args << "\n" << run.err;
  }
  RECOG_REQUIRE_FILE(video, testdata::Shared("tracking/motion/video.avi"));
  const std::string out = (dir_ / "contours.mp4").string();
  const Outcome run = Recog(Server() + " track --contour --annotate " + out + " " + video);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("tracking"), std::string::npos);
  EXPECT_NE(run.out.find("region"), std::string::npos);
  EXPECT_GT(std::filesystem::file_size(out), 10000u);
}

// A folder of recorded frames with one picture that does not decode: that one is named and
// skipped, the others are answered, and the exit status says a frame was lost.
TEST_F(RecogCliTest, TrackSkipsAPictureThatDoesNotDecode) {
  std::filesystem::create_directories(dir_ / "frames");
  for (int i = 1; i <= 3; ++i) {
    WriteFile(absl::StrCat("frames/", i, ".png"),
              i == 2 ? std::string("not a png")
                     : testing_server::EncodePng(testing_server::TexturedImage(320, 240, 7)));
  }
  const Outcome run = Recog(Server() + " track --contour " + (dir_ / "frames").string());
  EXPECT_EQ(run.exit_code, 1) << run.err;
  EXPECT_NE(run.err.find("skipped"), std::string::npos) << run.err;
  EXPECT_NE(run.err.find("2.png"), std::string::npos) << run.err;
  EXPECT_NE(run.out.find("frame 1 "), std::string::npos) << run.out;
  EXPECT_EQ(run.out.find("frame 2 "), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("frame 3 "), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("2 frames, 0 tracked, 1 skipped"), std::string::npos) << run.out;
}

// A recording is sent frame by frame, each detection in its frame's turn: every answer carries
// its own frame's detection. Beside the tracking (the server's default), the first would not.
TEST_F(RecogCliTest, TrackAnswersEachFrameOfARecordingWithItsOwnDetection) {
  const std::string cao = WriteFile("teabox.cao", testing_server::kTeaboxCao);
  const std::string face = WriteFile(
      "face.png", testing_server::EncodePng(testing_server::TexturedImage(330, 160, 5)));
  // The picture's corners are CAD points 0, 3, 2 and 1 (testing_server::AddTeaboxFace).
  const Outcome learned = Recog(Server() + " --json learn --name teabox --width-m 0.165 --cad " +
                                cao + " --face 0,3,2,1 " + face);
  ASSERT_EQ(learned.exit_code, 0) << learned.err;
  const std::string id =
      ParseJson(learned.out).fields().at("object").struct_value().fields().at("id").string_value();
  const std::string k = WriteFile(
      "camera.yml",
      "%YAML:1.0\ncamera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n  dt: d\n"
      "  data: [700, 0, 160, 0, 700, 120, 0, 0, 1]\n");
  std::filesystem::create_directories(dir_ / "frames");
  for (int i = 1; i <= 2; ++i) {
    WriteFile(absl::StrCat("frames/", i, ".png"),
              testing_server::EncodePng(testing_server::NoiseImage(320, 240, i)));
  }
  const Outcome run = Recog(Server() + " --json track --object-id " + id + " --intrinsics " + k +
                            " " + (dir_ / "frames").string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::vector<std::string> lines = absl::StrSplit(run.out, '\n', absl::SkipEmpty());
  ASSERT_EQ(lines.size(), 2u) << run.out;
  for (const std::string& line : lines) {
    const Struct answer = ParseJson(line);
    ASSERT_TRUE(Has(answer, "state")) << line;
    EXPECT_EQ(answer.fields().at("state").string_value(), "TRACK_STATE_INITIALIZING") << line;
    ASSERT_TRUE(Has(answer, "detected")) << line;
    EXPECT_TRUE(answer.fields().at("detected").bool_value()) << line;
  }
}

// Denzler et al.'s statistical models through the CLI: learned from a folder of posed pictures,
// recognised and posed in a new one.
TEST_F(RecogCliTest, ViewsObjectLearnedRecognisedAndPosed) {
  const bench::ViewsSceneOptions options;
  const vision::PinholeCamera camera = bench::ViewsCamera(options);
  const std::string k = WriteFile(
      "camera.yml",
      absl::StrFormat("%%YAML:1.0\ncamera_matrix: !!opencv-matrix\n  rows: 3\n  cols: 3\n"
                      "  dt: d\n  data: [%.17g, 0, %.17g, 0, %.17g, %.17g, 0, 0, 1]\n",
                      camera.fx(), camera.cx(), camera.fy(), camera.cy()));
  const bench::ViewsObject object = bench::RandomViewsObject(15, 0.2, 51);
  std::filesystem::create_directories(dir_ / "views");
  int n = 0;
  for (const bench::ViewsScene& s : bench::RenderViews(&object, 40, options, 52)) {
    ++n;
    const Eigen::Vector3d t = s.camera_from_object.translation();
    const Eigen::Vector3d r = vision::LogSO3(s.camera_from_object.rotation());
    WriteFile(absl::StrCat("views/blob_cMo_", n, ".yaml"),
              absl::StrFormat("rows: 6\ncols: 1\ndata:\n  - [%.17g]\n  - [%.17g]\n  - [%.17g]\n"
                              "  - [%.17g]\n  - [%.17g]\n  - [%.17g]\n",
                              t.x(), t.y(), t.z(), r.x(), r.y(), r.z()));
    WriteFile(absl::StrCat("views/blob_image-", n, ".png"), testing_server::EncodePng(s.image));
  }
  const Outcome learned = Recog(Server() + " --json learn --name blob --views " +
                                (dir_ / "views").string() + " --intrinsics " + k);
  ASSERT_EQ(learned.exit_code, 0) << learned.err;
  const std::string id =
      ParseJson(learned.out).fields().at("object").struct_value().fields().at("id").string_value();

  const bench::ViewsScene seen = bench::RenderViews(&object, 1, options, 53).front();
  const std::string image = WriteFile("new.png", testing_server::EncodePng(seen.image));
  const Outcome found = Recog(Server() + " --json recognize --intrinsics " + k + " " + image);
  ASSERT_EQ(found.exit_code, 0) << found.err;
  const Struct detection =
      ParseJson(found.out).fields().at("detections").list_value().values(0).struct_value();
  EXPECT_TRUE(detection.fields().at("present").bool_value()) << found.out;
  EXPECT_TRUE(Has(detection, "pose"));

  const Outcome posed =
      Recog(Server() + " --json pose --object-id " + id + " --intrinsics " + k + " " + image);
  ASSERT_EQ(posed.exit_code, 0) << posed.err;
  const Struct pose = ParseJson(posed.out).fields().at("detection").struct_value();
  const auto& t = pose.fields().at("pose").struct_value().fields().at("translation").list_value();
  EXPECT_NEAR(t.values(2).number_value(), seen.camera_from_object.translation().z(), 0.02);

  for (const std::string args :
       {"learn --name b --views d", "learn --name b --views d --intrinsics k.yml x.png",
        "learn --name b --views d --intrinsics k.yml --width-m 0.1",
        "learn --name b --intrinsics k.yml x.png"}) {
    EXPECT_EQ(Recog(Server() + " " + args).exit_code, 2) << args;
  }
}

}  // namespace
