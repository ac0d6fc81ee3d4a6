add_library(recognition_store STATIC sqlite_model_store.cc)
target_include_directories(recognition_store PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(recognition_store
  PUBLIC absl::status absl::statusor
  PRIVATE SQLite::SQLite3 absl::strings absl::synchronization)
