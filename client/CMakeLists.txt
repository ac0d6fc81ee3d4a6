# recognition_client (the C++ client library: proto and gRPC only) and the recog CLI.

# grpc.health.v1 stubs from grpc-proto. libgrpc++ serves health through upb, not through these
# protobuf descriptors, so this copy does not clash with it (unlike reflection.proto).
# APPEND_PATH: the file lies outside this source dir, so it is generated flat ("health.pb.h").
set(RECOG_GRPC_PROTO_DIR "/usr/share/grpc-proto" CACHE PATH "grpc-proto's .proto files")
add_library(recognition_health_proto STATIC ${RECOG_GRPC_PROTO_DIR}/grpc/health/v1/health.proto)
target_link_libraries(recognition_health_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(recognition_health_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET recognition_health_proto LANGUAGE cpp APPEND_PATH
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET recognition_health_proto LANGUAGE grpc APPEND_PATH
                  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})

add_library(recognition_client STATIC recognition_client.cc)
target_include_directories(recognition_client PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(recognition_client
  PUBLIC recognition_proto gRPC::grpc++ absl::status absl::statusor absl::time
  PRIVATE recognition_health_proto)

# OpenCV and vision's shape reader are the CLI's alone: they draw --annotate output (the client
# library stays proto and gRPC only).
add_executable(recog recog_main.cc cli_args.cc annotate.cc annotate_cloud.cc track_video.cc)
target_link_libraries(recog PRIVATE recognition_client recognition_vision recognition_vision_tracking
  recognition_vision_calibration
  recognition_vision_shape absl::strings
  absl::str_format opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
