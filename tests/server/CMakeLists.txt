# grpc.health.v1 client stubs for the health test. libgrpc++ serves health through upb, not through
# these protobuf descriptors, so this copy does not clash with it (unlike reflection.proto).
set(RECOG_GRPC_PROTO_DIR "/usr/share/grpc-proto" CACHE PATH "grpc-proto's .proto files")
add_library(recognition_test_health_proto STATIC ${RECOG_GRPC_PROTO_DIR}/grpc/health/v1/health.proto)
target_link_libraries(recognition_test_health_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_include_directories(recognition_test_health_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
# APPEND_PATH: the file lies outside this source dir, so it is generated flat ("health.pb.h").
protobuf_generate(TARGET recognition_test_health_proto LANGUAGE cpp APPEND_PATH
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET recognition_test_health_proto LANGUAGE grpc APPEND_PATH
                  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
                  PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})

# A server on a loopback port over a temp store, shared with tests/client.
add_library(recognition_test_server STATIC test_server.cc)
target_include_directories(recognition_test_server PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(recognition_test_server
  PUBLIC recognition_service recognition_store opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs absl::strings)

recog_add_test(server_admission_gate_test admission_gate_test.cc LIBS recognition_service)
recog_add_test(server_service_test service_test.cc
  LIBS recognition_test_server recognition_test_health_proto)
recog_add_test(server_end_to_end_test end_to_end_test.cc
  LIBS recognition_test_server opencv_imgproc opencv_imgcodecs)
