# A server on a loopback port over a temp store, shared with tests/client.
add_library(recognition_test_server STATIC test_server.cc)
target_include_directories(recognition_test_server PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(recognition_test_server
  PUBLIC recognition_service recognition_store recognition_vision opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs absl::strings)

recog_add_test(server_admission_gate_test admission_gate_test.cc LIBS recognition_service)
recog_add_test(server_heap_test heap_test.cc LIBS recognition_service)
recog_add_test(server_service_test service_test.cc
  LIBS recognition_test_server recognition_health_proto opencv_imgproc opencv_calib3d)
recog_add_test(server_end_to_end_test end_to_end_test.cc
  LIBS recognition_test_server opencv_imgproc opencv_imgcodecs)
recog_add_test(server_shape_family_test shape_family_test.cc
  LIBS recognition_test_server recognition_vision_shape Eigen3::Eigen)
recog_add_test(server_track_stream_test track_stream_test.cc
  LIBS recognition_test_server recognition_vision_tracking opencv_imgproc opencv_imgcodecs)
recog_add_test(server_hand_eye_calibration_test hand_eye_calibration_test.cc
  LIBS recognition_test_server recog_bench_handeye recognition_vision_calibration gRPC::grpc++)
recog_add_test(server_views_family_test views_family_test.cc
  LIBS recognition_test_server recog_bench_em gRPC::grpc++)
