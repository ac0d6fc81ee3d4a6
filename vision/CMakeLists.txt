# Algorithms: pure C++ on OpenCV and Eigen. No gRPC, no SQL, no proto.
add_library(recognition_vision STATIC
  image_io.cc
  image_header.cc
  zernike.cc
  scale_space.cc
  homography.cc
  planar_model.cc
  view_simulation.cc
  planar_recognizer.cc)
target_include_directories(recognition_vision PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(recognition_vision
  PUBLIC opencv_core absl::status absl::statusor
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_features2d opencv_flann opencv_calib3d Eigen3::Eigen)
