recog_add_test(sqlite_model_store_test sqlite_model_store_test.cc
  LIBS recognition_store SQLite::SQLite3 absl::strings)
