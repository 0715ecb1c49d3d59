find_package(GTest REQUIRED)
include(GoogleTest)

# Paths tests read, as compile definitions: never relative to the working directory.
set(MIMIC_TEST_DEFINITIONS
  MIMIC_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  MIMIC_ASSIMP_MODELS_DIR="/usr/share/assimp/models"
  MIMIC_OPENCV_SAMPLES_DIR="/usr/share/doc/opencv-doc/examples/data"
  MIMIC_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp")

function(mimic_add_test name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE mimic::mimic mimic_warnings GTest::gtest_main ${ARGN})
  target_compile_definitions(${name} PRIVATE ${MIMIC_TEST_DEFINITIONS})
  # Internal headers (e.g. the autodiff residual that checks the analytic one).
  target_link_libraries(${name} PRIVATE mimic_internal)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

mimic_add_test(test_geometry Ceres::ceres)
mimic_add_test(test_camera opencv_calib3d)
mimic_add_test(test_calibration opencv_calib3d opencv_imgproc opencv_imgcodecs)
mimic_add_test(test_click_init opencv_imgproc)
mimic_add_test(test_command_stream)
mimic_add_test(test_command_safety)
mimic_add_test(test_ros2)
mimic_add_test(test_mesh)
mimic_add_test(test_model)
mimic_add_test(test_render opencv_imgproc)
mimic_add_test(test_robot Ceres::ceres)
mimic_add_test(test_synthetic opencv_imgcodecs)
mimic_add_test(test_motion_capture)
mimic_add_test(test_camera_placement)
mimic_add_test(test_image_effects opencv_imgproc opencv_imgcodecs opencv_videoio)
mimic_add_test(test_frame_source opencv_imgproc opencv_imgcodecs opencv_videoio)
mimic_add_test(test_ml_estimator Ceres::ceres opencv_imgproc opencv_imgcodecs)
mimic_add_test(test_small_least_squares Ceres::ceres)
mimic_add_test(test_tracker opencv_imgproc opencv_imgcodecs)
mimic_add_test(test_keep_track opencv_imgproc opencv_imgcodecs)
mimic_add_test(test_motion_blur)
mimic_add_test(test_keypoint_map opencv_imgproc)
mimic_add_test(test_joint_uncertainty opencv_imgproc)
mimic_add_test(test_csv_columns)
mimic_add_test(test_data_files)
mimic_add_test(test_v4l2_camera opencv_imgproc opencv_imgcodecs)
target_sources(test_v4l2_camera PRIVATE fake_v4l2_device.cc)
mimic_add_test(test_live_source opencv_imgproc opencv_imgcodecs)
target_sources(test_live_source PRIVATE fake_v4l2_device.cc)

# The live capture path's cost per 640x480 frame (Google Benchmark); the test only checks that it
# builds and runs (about 2 s): see bench_capture.cc for a measuring run. (0.01 s of timed time
# would take ~7-9 s: the fake's untimed buffer fill dwarfs the timed Next() of a GREY frame.)
find_package(benchmark REQUIRED)
add_executable(bench_capture bench_capture.cc fake_v4l2_device.cc)
target_link_libraries(bench_capture PRIVATE mimic::mimic mimic_warnings benchmark::benchmark
  opencv_imgproc opencv_imgcodecs)
add_test(NAME bench.capture COMMAND bench_capture --benchmark_min_time=0.002)
# A benchmark that SkipWithError()s (a lost frame, a wrong format) does not change the exit code.
set_tests_properties(bench.capture PROPERTIES FAIL_REGULAR_EXPRESSION "ERROR OCCURRED")
# The tracker's cost per frame (Google Benchmark): its steps on seed_arm, chains of 2 to 16 links
# and point budgets of 500 to 4000 per link; see bench_tracker.cc for a measuring run. The test
# only checks that it builds and that every frame it times is tracked (each benchmark times one
# or two frames; the frames' rendering and the initialisations make most of its few seconds).
add_executable(bench_tracker bench_tracker.cc)
target_link_libraries(bench_tracker PRIVATE mimic::mimic mimic_warnings benchmark::benchmark
  GTest::gtest opencv_imgproc opencv_imgcodecs)
target_compile_definitions(bench_tracker PRIVATE ${MIMIC_TEST_DEFINITIONS})
add_test(NAME bench.tracker COMMAND bench_tracker --benchmark_min_time=0.002)
# A lost frame SkipWithError()s, which does not change the exit code.
set_tests_properties(bench.tracker PROPERTIES FAIL_REGULAR_EXPRESSION "ERROR OCCURRED")
# The 8-link chain through the seed's lens over all its frames (about 25 iterations of 28 ms):
# the joint solve holds it, the decomposed one loses it at frame 15.
add_test(NAME bench.tracker.seed_lens
  COMMAND bench_tracker --benchmark_filter=ChainSeedLens/links:8 --benchmark_min_time=0.8)
set_tests_properties(bench.tracker.seed_lens PROPERTIES FAIL_REGULAR_EXPRESSION "ERROR OCCURRED")
# mimic-track on a fake camera, for tests/e2e/test_live_cli.py.
add_executable(fake_camera_track fake_camera_track.cc fake_v4l2_device.cc)
target_link_libraries(fake_camera_track PRIVATE mimic::commands mimic_warnings opencv_imgproc opencv_imgcodecs)
# A ROS 2 JointState subscriber from ROS 2's own IDL (not mimic's code), for
# tests/e2e/test_ros2_loopback.py.
if(MIMIC_WITH_DDS)
  set(mimic_test_idl_dir ${CMAKE_CURRENT_BINARY_DIR}/ros2_idl)
  add_custom_command(
    OUTPUT ${mimic_test_idl_dir}/joint_state_dds_.c ${mimic_test_idl_dir}/joint_state_dds_.h
    COMMAND ${CMAKE_COMMAND} -E make_directory ${mimic_test_idl_dir}
    COMMAND ${MIMIC_IDLC} -t -Wno-implicit-extensibility -o ${mimic_test_idl_dir}
            ${CMAKE_CURRENT_SOURCE_DIR}/ros2/joint_state_dds_.idl
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/ros2/joint_state_dds_.idl
    COMMENT "idlc: the test's ROS 2 message types")
  add_executable(ros2_joint_state_listener ros2_joint_state_listener.cc
    ${mimic_test_idl_dir}/joint_state_dds_.c)
  target_include_directories(ros2_joint_state_listener PRIVATE ${mimic_test_idl_dir})
  target_link_libraries(ros2_joint_state_listener PRIVATE CycloneDDS::ddsc mimic_warnings)
endif()
# mimic-calibrate on a fake camera, for tests/e2e/test_calibrate_cli.py.
add_executable(fake_camera_calibrate fake_camera_calibrate.cc fake_v4l2_device.cc)
target_link_libraries(fake_camera_calibrate PRIVATE mimic::commands mimic_warnings opencv_imgproc opencv_imgcodecs)
# The C++ code follows .clang-format (Debian's clang-format; `clang-format -i FILE` fixes a file).
find_program(MIMIC_CLANG_FORMAT clang-format REQUIRED)
file(GLOB_RECURSE mimic_cxx_files CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/apps/*.cc ${PROJECT_SOURCE_DIR}/apps/*.h
  ${PROJECT_SOURCE_DIR}/include/*.h
  ${PROJECT_SOURCE_DIR}/src/*.cc ${PROJECT_SOURCE_DIR}/src/*.h
  ${PROJECT_SOURCE_DIR}/tests/*.cc ${PROJECT_SOURCE_DIR}/tests/*.h)
add_test(NAME style.clang_format COMMAND ${MIMIC_CLANG_FORMAT} --dry-run --Werror ${mimic_cxx_files})
set_tests_properties(style.clang_format PROPERTIES TIMEOUT 120 LABELS style)

# The writers on a full disk (a file-size limit): the file named, every file complete (the CSV
# files, the YAML files, images, the overlay folder and video).
add_executable(test_writers test_writers.cc)
target_link_libraries(test_writers PRIVATE mimic::mimic mimic_warnings GTest::gtest_main opencv_imgcodecs
  opencv_imgproc opencv_videoio)
target_compile_definitions(test_writers PRIVATE ${MIMIC_TEST_DEFINITIONS})
gtest_discover_tests(test_writers TEST_PREFIX "writer." DISCOVERY_TIMEOUT 60)

# The soak tool (apps/soak_track.cc) on 2,000 frames of seed_arm (soak.short), and fault runs of
# mimic-track (faults.cli): the camera vanishing and coming back, the command receiver gone, a full
# disk (for mimic-synth and mimic-robot too). pytest suites as python/CMakeLists.txt runs the
# others (their files go to tmp/NAME here).
function(mimic_add_e2e name file)
  add_test(NAME ${name}
    COMMAND ${MIMIC_PYTHON} -m pytest -c ${CMAKE_CURRENT_SOURCE_DIR}/pytest.ini
            ${CMAKE_CURRENT_SOURCE_DIR}/${file} --basetemp=${CMAKE_CURRENT_BINARY_DIR}/tmp/${name}
            ${ARGN})
  set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED seed_arm_sequence TIMEOUT 300)
endfunction()
mimic_add_e2e(soak.short e2e/test_soak.py
  --soak-track=$<TARGET_FILE:soak_track> --sequence=${CMAKE_BINARY_DIR}/sequences/seed_arm)
set_tests_properties(soak.short PROPERTIES LABELS "python;soak")
mimic_add_e2e(faults.cli e2e/test_faults.py
  --mimic-track=$<TARGET_FILE:mimic-track> --fake-camera-track=$<TARGET_FILE:fake_camera_track>
  --mimic-synth=$<TARGET_FILE:mimic-synth> --mimic-robot=$<TARGET_FILE:mimic-robot>
  --sequence=${CMAKE_BINARY_DIR}/sequences/seed_arm --data=${PROJECT_SOURCE_DIR}/data)
set_tests_properties(faults.cli PROPERTIES LABELS "python;live;robot")
