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
option(MIMIC_WITH_V4L2 "Live cameras through libv4l2 (OFF: files and videos only)" ON)
option(MIMIC_WITH_ROBOT "Robots: URDF, retargeting, mimic-robot, mimic-track --robot/--send" ON)
option(MIMIC_WITH_DDS "ROS 2 commands over Cyclone DDS (--send/--listen ros2:TOPIC; needs MIMIC_WITH_ROBOT)" ON)
option(MIMIC_FUZZ "libFuzzer targets for the loaders (clang)" OFF)
if(NOT MIMIC_WITH_ROBOT)
  set(MIMIC_WITH_DDS OFF)
endif()
if(MIMIC_ENABLE_SANITIZERS AND MIMIC_ENABLE_TSAN)
  message(FATAL_ERROR "MIMIC_ENABLE_TSAN cannot be combined with MIMIC_ENABLE_SANITIZERS")
endif()
if(MIMIC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "MIMIC_FUZZ needs clang (libFuzzer): CC=clang CXX=clang++ cmake ...")
  endif()
  if(MIMIC_ENABLE_SANITIZERS OR MIMIC_ENABLE_TSAN)
    message(FATAL_ERROR "MIMIC_FUZZ brings its own sanitizers: leave MIMIC_ENABLE_SANITIZERS/TSAN off")
  endif()
  # Every target (the library, the apps): coverage for libFuzzer, AddressSanitizer
  # and UndefinedBehaviorSanitizer, each report fatal. tests/fuzz links -fsanitize=fuzzer.
  # -O1 -gline-tables-only, as OSS-Fuzz builds (after the build type's flags, so they win):
  # line numbers in the reports, and a build about half as long as -O3 -g (CI builds it).
  add_compile_options(-O1 -gline-tables-only -fno-omit-frame-pointer
                      -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # The fuzzers do not reach the DDS code (fuzz_command parses the UDP stream's commands).
  set(MIMIC_WITH_DDS OFF)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV 4.5.3 REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d features2d
             highgui)  # 4.5.3: SQPnP
find_package(Ceres REQUIRED)
find_package(assimp REQUIRED)
# The commands' command lines (Debian's libcli11-dev, header-only).
find_package(CLI11 CONFIG REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
if(MIMIC_WITH_ROBOT)
  pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)
endif()
if(MIMIC_WITH_V4L2)
  pkg_check_modules(LIBV4L2 REQUIRED IMPORTED_TARGET libv4l2)
endif()
if(MIMIC_WITH_DDS)
  # Debian's cyclonedds-dev; its IDL compiler idlc is in cyclonedds-tools, and
  # the C it generates (the ROS 2 message types) needs a C compiler.
  enable_language(C)
  find_package(CycloneDDS 0.10 CONFIG REQUIRED)
  find_program(MIMIC_IDLC idlc REQUIRED)
endif()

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
  # -fno-sanitize-recover: undefined behaviour halts like an ASan error does.
  # GCC's flow analysis sees through ASan's instrumentation badly and warns of
  # uninitialised values inside libstdc++ (std::regex) that are not.
  target_compile_options(mimic_warnings INTERFACE -fsanitize=address,undefined
                         -fno-sanitize-recover=all -fno-omit-frame-pointer
                         $<$<CXX_COMPILER_ID:GNU>:-Wno-maybe-uninitialized>)
  target_link_options(mimic_warnings INTERFACE -fsanitize=address,undefined)
endif()
if(MIMIC_ENABLE_TSAN)
  target_compile_options(mimic_warnings INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(mimic_warnings INTERFACE -fsanitize=thread)
endif()

include(GNUInstallDirs)
add_subdirectory(src)
add_subdirectory(apps)
include(cmake/MimicInstall.cmake)

if(MIMIC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  add_subdirectory(python)
endif()
if(MIMIC_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
