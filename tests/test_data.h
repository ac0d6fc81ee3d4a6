// Locating real test data. It lives outside the repository (../shared/data, Debian's opencv-doc), so a
// test that needs it skips with the reason when it is absent, and fails instead under CI=true.
#ifndef RECOGNITION_TESTS_TEST_DATA_H_
#define RECOGNITION_TESTS_TEST_DATA_H_

#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>

#include <gtest/gtest.h>

namespace testdata {

inline bool InCi() {
  const char* ci = std::getenv("CI");
  return ci != nullptr && std::string_view(ci) == "true";
}

// ../shared/data/<relative>
inline std::string Shared(std::string_view relative) {
  return std::string(RECOG_SHARED_DATA_DIR) + "/" + std::string(relative);
}

// /usr/share/doc/opencv-doc/examples/data/<relative>
inline std::string OpencvDoc(std::string_view relative) {
  return std::string(RECOG_OPENCV_DOC_DATA_DIR) + "/" + std::string(relative);
}

}  // namespace testdata

// Declares `var` = `path`; skips the test (fails under CI=true) if the file is missing.
#define RECOG_REQUIRE_FILE(var, path)                                                      \
  const std::string var = (path);                                                          \
  if (!std::filesystem::exists(var)) {                                                     \
    if (::testdata::InCi()) FAIL() << "test data missing under CI=true: " << var;          \
    GTEST_SKIP() << "test data not found (needs ../shared/data or opencv-doc): " << var;   \
  }

#endif  // RECOGNITION_TESTS_TEST_DATA_H_
