#include "bench/track_runner.h"

#include <string>

#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

namespace bench {
namespace {

google::protobuf::Struct Parsed(const std::string& json) {
  google::protobuf::Struct parsed;
  EXPECT_TRUE(google::protobuf::util::JsonStringToMessage(json, &parsed).ok()) << json;
  return parsed;
}

// `recog-bench stream` writes the object `track` writes under "stream", with issue 7's keys.
TEST(TrackReport, StreamAloneWritesTheSameStreamObjectAsTrack) {
  StreamFigures figures;
  figures.frames_per_stream = 1000;
  figures.fps_one_stream = 240;
  figures.fps_per_stream_4 = 60;
  figures.latency = {0.8, 1.9};
  figures.dropped_frames = 2480;
  const google::protobuf::Struct alone = Parsed(StreamBenchJson(figures));
  EXPECT_EQ(alone.fields().at("suite").string_value(), "stream");
  const google::protobuf::Struct& stream = alone.fields().at("stream").struct_value();
  for (const char* key :
       {"fps_one_stream", "fps_per_stream_4", "p99_latency_ms", "dropped_frames"}) {
    EXPECT_TRUE(stream.fields().contains(key)) << key;
  }
  EXPECT_EQ(stream.fields().at("p99_latency_ms").number_value(), 1.9);
  EXPECT_EQ(stream.fields().at("dropped_frames").number_value(), 2480);

  const google::protobuf::Struct within = Parsed(TrackBenchJson(TrackBenchResult(), &figures));
  EXPECT_EQ(within.fields().at("suite").string_value(), "track");
  EXPECT_EQ(within.fields().at("stream").DebugString(), alone.fields().at("stream").DebugString());
}

}  // namespace
}  // namespace bench
