# The gRPC transport: recognition_service (hostable in-process) and the recognition-server executable.
add_library(recognition_service STATIC
  admission_gate.cc
  camera_input.cc
  contour_tracker.cc
  grpc_status.cc
  hand_eye_calibration.cc
  heap.cc
  image_input.cc
  model_cache.cc
  model_family.cc
  planar_family.cc
  planar_tracker.cc
  shape_family.cc
  track_stream.cc
  views_family.cc
  recognition_service.cc
  server.cc)
target_include_directories(recognition_service PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(recognition_service
  PUBLIC recognition_proto recognition_store gRPC::grpc++ Eigen3::Eigen absl::status absl::statusor
  PRIVATE recognition_vision recognition_vision_calibration recognition_vision_contour
    recognition_vision_shape recognition_vision_views
    recognition_vision_tracking gRPC::grpc++_reflection absl::strings absl::str_format)

add_executable(recognition-server main.cc)
target_link_libraries(recognition-server PRIVATE recognition_service absl::flags absl::flags_parse
  absl::flags_usage)
