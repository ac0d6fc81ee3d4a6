# recognition_client (the C++ client library: proto and gRPC only) and the recog CLI.
add_library(recognition_client STATIC recognition_client.cc)
target_include_directories(recognition_client PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(recognition_client
  PUBLIC recognition_proto gRPC::grpc++ absl::status absl::statusor absl::time)

# OpenCV is the CLI's alone: it draws --annotate output.
add_executable(recog recog_main.cc cli_args.cc annotate.cc)
target_link_libraries(recog PRIVATE recognition_client absl::strings absl::str_format
  opencv_core opencv_imgproc opencv_imgcodecs)
