recog_add_test(client_library_test recognition_client_test.cc
  LIBS recognition_client recognition_test_server)

# Runs the recog binary (RECOG_BIN_DIR/recog) as a child process.
recog_add_test(client_cli_test recog_cli_test.cc
  LIBS recognition_test_server recog_bench_em protobuf::libprotobuf opencv_core opencv_imgcodecs
    absl::str_format)
add_dependencies(client_cli_test recog)
