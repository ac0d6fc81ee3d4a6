cmake_minimum_required(VERSION 3.25)
# C is enabled because OpenCV's and PCL's CMake configs on Debian 12 probe MPI::MPI_C (see docs/architecture.md).
project(recognition VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(Threads REQUIRED)
find_package(absl CONFIG REQUIRED)
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio features2d flann calib3d)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
# PCL reads mesh and cloud files (vision/shape/); its config needs C enabled (see above).
find_package(PCL 1.13 REQUIRED COMPONENTS common io kdtree search features registration)
find_package(SQLite3 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)

# Real test data lives beside the checkout (never in it); sample images ship in Debian's opencv-doc.
set(RECOG_SHARED_DATA_DIR "${CMAKE_SOURCE_DIR}/../shared/data" CACHE PATH "Shared test data")
set(RECOG_OPENCV_DOC_DATA_DIR "/usr/share/doc/opencv-doc/examples/data" CACHE PATH "opencv-doc sample data")

add_subdirectory(proto)
add_subdirectory(vision)
add_subdirectory(store)
add_subdirectory(server)
add_subdirectory(client)
add_subdirectory(bench)

enable_testing()
add_subdirectory(tests)
