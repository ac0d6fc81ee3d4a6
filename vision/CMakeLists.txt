# Algorithms: pure C++ on OpenCV, PCL and Eigen. No gRPC, no SQL, no proto. One folder per model
# family (planar/, shape/, tracking/), shared pieces in io/ (image decoding, camera files, the model
# codec) and geometry/ (homography, Lie groups, the camera).
add_library(recognition_vision STATIC
  io/image_io.cc
  io/image_header.cc
  io/camera_file.cc
  geometry/homography.cc
  geometry/se3.cc
  geometry/pinhole_camera.cc
  planar/zernike.cc
  planar/scale_space.cc
  planar/planar_model.cc
  planar/view_simulation.cc
  planar/planar_recognizer.cc
  planar/direct_alignment.cc
  planar/planar_pose.cc)
target_include_directories(recognition_vision PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(recognition_vision
  PUBLIC opencv_core Eigen3::Eigen absl::status absl::statusor
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_features2d opencv_flann opencv_calib3d)

# Edge tracking of CAD models (Drummond and Cipolla, Kim and Kweon section V).
add_library(recognition_vision_tracking STATIC
  tracking/cad_model.cc
  tracking/edge_tracker.cc
  tracking/model_view.cc
  tracking/surface_appearance.cc
  tracking/track_session.cc)
target_include_directories(recognition_vision_tracking PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(recognition_vision_tracking
  PUBLIC recognition_vision opencv_core Eigen3::Eigen absl::status absl::statusor
  PRIVATE opencv_imgproc absl::strings)

# Shape (3D) models: PCL stays private so its headers and VTK never reach the library's users.
add_library(recognition_vision_shape STATIC
  shape/cloud_ops.cc
  shape/ppf_model.cc
  shape/ppf_matcher.cc
  shape/shape_input.cc)
target_include_directories(recognition_vision_shape PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_include_directories(recognition_vision_shape PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(recognition_vision_shape
  PUBLIC Eigen3::Eigen absl::status absl::statusor
  PRIVATE ${PCL_LIBRARIES})

# Hand-eye calibration and the calibration targets it sees (Denzler et al. section 2).
add_library(recognition_vision_calibration STATIC
  calibration/hand_eye.cc
  calibration/calibration_target.cc
  calibration/station_files.cc)
target_include_directories(recognition_vision_calibration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(recognition_vision_calibration
  PUBLIC recognition_vision opencv_core Eigen3::Eigen absl::status absl::statusor
  PRIVATE opencv_imgproc opencv_calib3d opencv_aruco absl::strings absl::str_format)

# Attention by difference images and active-contour tracking (Denzler et al., section 4).
add_library(recognition_vision_contour STATIC
  contour/attention.cc
  contour/snake.cc)
target_include_directories(recognition_vision_contour PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(recognition_vision_contour
  PUBLIC recognition_vision opencv_core absl::status absl::statusor
  PRIVATE opencv_imgproc)

# Statistical 3D object models learned from posed views by EM (Denzler et al., IROS 1994).
add_library(recognition_vision_views STATIC
  views/views_model.cc
  views/point_features.cc
  views/em_learning.cc
  views/views_matcher.cc)
target_include_directories(recognition_vision_views PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(recognition_vision_views
  PUBLIC recognition_vision opencv_core Eigen3::Eigen absl::status absl::statusor
  PRIVATE opencv_imgproc absl::strings)
