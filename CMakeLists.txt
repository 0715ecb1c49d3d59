cmake_minimum_required(VERSION 3.20)
project(mimic VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(MIMIC_BUILD_TESTS "Build the GoogleTest suite and register the Python checks" ON)
option(MIMIC_ENABLE_SANITIZERS "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MIMIC_ENABLE_TSAN "Build with ThreadSanitizer (the capture thread; not with the other sanitizers)" OFF)
option(MIMIC_WERROR "Treat compiler warnings as errors (the test command and CI use it)" OFF)
if(MIMIC_ENABLE_SANITIZERS AND MIMIC_ENABLE_TSAN)
  message(FATAL_ERROR "MIMIC_ENABLE_TSAN cannot be combined with MIMIC_ENABLE_SANITIZERS")
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d highgui)
find_package(Ceres REQUIRED)
find_package(assimp REQUIRED)
# mimic-calibrate's command line (Debian's libcli11-dev, header-only).
find_package(CLI11 CONFIG REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
pkg_check_modules(LIBV4L2 REQUIRED IMPORTED_TARGET libv4l2)

# The interpreter that sees Debian's python3-numpy and python3-matplotlib.
set(MIMIC_PYTHON /usr/bin/python3 CACHE FILEPATH "Python interpreter for the analysis suite")

# data/csv_columns.txt -> mimic/csv_columns.h: the CSV columns, defined once
# for C++ and Python.
set(MIMIC_CSV_COLUMNS_FILE ${CMAKE_CURRENT_SOURCE_DIR}/data/csv_columns.txt)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${MIMIC_CSV_COLUMNS_FILE})
file(STRINGS ${MIMIC_CSV_COLUMNS_FILE} mimic_csv_lines REGEX "^[a-z_]+\\.csv:")
set(MIMIC_CSV_TABLE "")
foreach(line IN LISTS mimic_csv_lines)
  string(REGEX MATCH "^([a-z_]+\\.csv): *(.*)$" unused "${line}")
  set(file_name "${CMAKE_MATCH_1}")
  string(REGEX REPLACE " *\\| *" "," columns "${CMAKE_MATCH_2}")
  string(STRIP "${columns}" columns)
  string(APPEND MIMIC_CSV_TABLE "    {\"${file_name}\", \"${columns}\"},\n")
endforeach()
configure_file(cmake/csv_columns.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/mimic/csv_columns.h @ONLY)

add_library(mimic_warnings INTERFACE)
target_compile_options(mimic_warnings INTERFACE -Wall -Wextra -Wpedantic)
if(MIMIC_WERROR)
  target_compile_options(mimic_warnings INTERFACE -Werror)
endif()
if(MIMIC_ENABLE_SANITIZERS)
  target_compile_options(mimic_warnings INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(mimic_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(MIMIC_ENABLE_TSAN)
  target_compile_options(mimic_warnings INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(mimic_warnings INTERFACE -fsanitize=thread)
endif()

add_library(mimic
  src/calibration.cc
  src/camera.cc
  src/check.cc
  src/click_init.cc
  src/command_stream.cc
  src/data_files.cc
  src/display.cc
  src/frame_source.cc
  src/geometry.cc
  src/image_pyramid.cc
  src/initialize.cc
  src/live_source.cc
  src/ml_estimator.cc
  src/mesh.cc
  src/model.cc
  src/observation_points.cc
  src/render.cc
  src/robot.cc
  src/robot_view.cc
  src/synthetic.cc
  src/teleoperation.cc
  src/tracker.cc
  src/v4l2_camera.cc
  src/writers.cc
  src/yaml_io.cc
)
add_library(mimic::mimic ALIAS mimic)
# Where the bundled data is found at run time (data_files.h): installed as
# share/mimic, beside bin/ wherever the prefix is, or the source tree's data/.
include(GNUInstallDirs)
file(RELATIVE_PATH MIMIC_DATA_RELATIVE_TO_BIN
  ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_DATADIR}/mimic)
set_property(SOURCE src/data_files.cc APPEND PROPERTY COMPILE_DEFINITIONS
  MIMIC_VERSION="${PROJECT_VERSION}"
  MIMIC_DATA_RELATIVE_TO_BIN="${MIMIC_DATA_RELATIVE_TO_BIN}"
  MIMIC_INSTALL_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/mimic"
  MIMIC_SOURCE_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
target_include_directories(mimic PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(mimic
  PUBLIC Eigen3::Eigen opencv_core
  PRIVATE Ceres::ceres
  PRIVATE PkgConfig::URDFDOM PkgConfig::LIBV4L2
  PRIVATE opencv_calib3d  # calibration.cc
  PRIVATE opencv_imgproc opencv_imgcodecs opencv_videoio assimp::assimp Threads::Threads
  $<BUILD_INTERFACE:mimic_warnings>)

add_subdirectory(apps)
include(cmake/MimicInstall.cmake)

if(MIMIC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(python)
endif()
