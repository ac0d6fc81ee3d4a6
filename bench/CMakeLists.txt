# recog-bench: accuracy and speed of the planar recogniser against the paper's pipeline and a SIFT peer.
# recog-microbench: Google Benchmark timings of the same stages on one 640x480 scene.

add_library(recog_bench_planar STATIC
  json_writer.cc
  planar_dataset.cc
  synthetic_scenes.cc
  hard_objects.cc
  distractors.cc
  repeatability.cc
  planar_eval.cc
  sift_pipeline.cc
  zernike_pipeline.cc
  planar_report.cc
  planar_runner.cc)
target_include_directories(recog_bench_planar PUBLIC ${CMAKE_SOURCE_DIR})
target_compile_definitions(recog_bench_planar PUBLIC
  RECOG_OPENCV_DOC_DATA_DIR="${RECOG_OPENCV_DOC_DATA_DIR}")
target_link_libraries(recog_bench_planar
  PUBLIC recognition_vision opencv_core absl::status absl::statusor
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_videoio opencv_features2d opencv_flann opencv_calib3d
          absl::str_format)

# The 3D suite: synthetic depth scenes, Mian/Stanford loaders, OpenCV's PPF3DDetector and PCL's
# PPFRegistration as the peers. PCL (for the Kinect PCD) stays private like in vision/.
add_library(recog_bench_ppf STATIC
  ppf_scenes.cc
  ppf_datasets.cc
  ppf_eval.cc
  ppf_opencv_pipeline.cc
  ppf_ours_pipeline.cc
  ppf_pcl_pipeline.cc
  ppf_runner.cc)
target_include_directories(recog_bench_ppf PUBLIC ${CMAKE_SOURCE_DIR})
target_include_directories(recog_bench_ppf PRIVATE ${PCL_INCLUDE_DIRS})
target_link_libraries(recog_bench_ppf
  PUBLIC Eigen3::Eigen absl::status absl::statusor
  PRIVATE recognition_vision_shape opencv_core opencv_surface_matching absl::strings
          absl::str_format ${PCL_LIBRARIES})

# The tracking suite: teabox-layout datasets, rendered box sequences, OpenCV contrib's rapid as the
# peer, and TrackStream end to end through a loopback server.
add_library(recog_bench_track STATIC
  track_dataset.cc
  track_scenes.cc
  track_rapid.cc
  track_runner.cc)
target_include_directories(recog_bench_track PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(recog_bench_track
  PUBLIC recognition_vision_tracking opencv_core absl::status absl::statusor
  PRIVATE recog_bench_planar recognition_service recognition_store recognition_proto gRPC::grpc++
          opencv_imgproc opencv_imgcodecs opencv_calib3d opencv_rapid absl::strings absl::str_format)

# The hand-eye suite: our three methods against every method of OpenCV's calibrateHandEye.
add_library(recog_bench_handeye STATIC
  handeye_dataset.cc
  handeye_runner.cc)
target_include_directories(recog_bench_handeye PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(recog_bench_handeye
  PUBLIC recognition_vision_calibration absl::status absl::statusor
  PRIVATE recog_bench_planar opencv_core opencv_imgcodecs opencv_calib3d absl::strings
          absl::str_format)

# The contour suite: a synthetic moving blob with exact masks, static-camera videos, a picture.
add_library(recog_bench_snake STATIC
  snake_scenes.cc
  snake_runner.cc)
target_include_directories(recog_bench_snake PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(recog_bench_snake
  PUBLIC opencv_core absl::status absl::statusor
  PRIVATE recognition_vision_contour recog_bench_planar opencv_imgproc opencv_imgcodecs
          opencv_videoio absl::strings absl::str_format)

# The views suite: Denzler et al.'s EM-learned point-feature models on rendered synthetic objects.
add_library(recog_bench_em STATIC
  views_scenes.cc
  em_runner.cc)
target_include_directories(recog_bench_em PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(recog_bench_em
  PUBLIC recognition_vision_views opencv_core Eigen3::Eigen absl::status absl::statusor
  PRIVATE recog_bench_planar opencv_imgproc absl::str_format)

add_executable(recog-bench recog_bench_main.cc)
target_compile_definitions(recog-bench PRIVATE
  RECOG_SURFACE_MATCHING_DATA_DIR="${RECOG_OPENCV_DOC_DATA_DIR}/../surface_matching/data")
target_link_libraries(recog-bench PRIVATE recog_bench_planar recog_bench_ppf recog_bench_track
  recog_bench_handeye recog_bench_snake recog_bench_em recognition_service opencv_core)

add_executable(recog-microbench planar_microbench.cc)
target_link_libraries(recog-microbench PRIVATE
  recog_bench_planar opencv_core opencv_imgproc opencv_imgcodecs opencv_features2d benchmark::benchmark)

# recog-grpc-bench: what the gRPC service adds to Recognize, against the in-process call.
add_executable(recog-grpc-bench grpc_overhead_bench.cc)
target_compile_definitions(recog-grpc-bench PRIVATE
  RECOG_OPENCV_DOC_DATA_DIR="${RECOG_OPENCV_DOC_DATA_DIR}")
target_link_libraries(recog-grpc-bench PRIVATE
  recognition_service recognition_client recognition_store recognition_vision
  opencv_core opencv_imgproc opencv_imgcodecs benchmark::benchmark)
