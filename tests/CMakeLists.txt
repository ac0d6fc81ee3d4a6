include(GoogleTest)

# recog_add_test(NAME source... LIBS lib...): one GoogleTest executable, its tests registered with ctest.
function(recog_add_test name)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${ARG_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE recognition_test_support ${ARG_LIBS} GTest::gtest_main GTest::gmock)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)
endfunction()

add_library(recognition_test_support INTERFACE)
target_include_directories(recognition_test_support INTERFACE ${CMAKE_SOURCE_DIR})
target_compile_definitions(recognition_test_support INTERFACE
  RECOG_SHARED_DATA_DIR="${RECOG_SHARED_DATA_DIR}"
  RECOG_OPENCV_DOC_DATA_DIR="${RECOG_OPENCV_DOC_DATA_DIR}"
  RECOG_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
target_link_libraries(recognition_test_support INTERFACE GTest::gtest)

add_subdirectory(vision)
add_subdirectory(store)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(bench)
