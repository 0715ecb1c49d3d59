find_package(GTest REQUIRED)
include(GoogleTest)

# Paths tests read, as compile definitions: never relative to the working directory.
set(MIMIC_TEST_DEFINITIONS
  MIMIC_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
  MIMIC_ASSIMP_MODELS_DIR="/usr/share/assimp/models"
  MIMIC_TEST_TMP_DIR="${CMAKE_CURRENT_BINARY_DIR}/tmp")

function(mimic_add_test name)
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE mimic::mimic mimic_warnings GTest::gtest_main ${ARGN})
  target_compile_definitions(${name} PRIVATE ${MIMIC_TEST_DEFINITIONS})
  # Internal headers (e.g. the autodiff residual that checks the analytic one).
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

mimic_add_test(test_geometry Ceres::ceres)
mimic_add_test(test_camera opencv_calib3d)
mimic_add_test(test_command_stream)
mimic_add_test(test_mesh)
mimic_add_test(test_model)
mimic_add_test(test_render opencv_imgproc)
mimic_add_test(test_robot Ceres::ceres)
# Robonaut 2's description, beside the project, never copied into it; the
# R2 tests fail (not skip) when it is absent.
target_compile_definitions(test_robot PRIVATE
  MIMIC_R2_DIR="${PROJECT_SOURCE_DIR}/../shared/robots/r2")
mimic_add_test(test_synthetic opencv_imgcodecs)
mimic_add_test(test_frame_source opencv_imgproc opencv_imgcodecs opencv_videoio)
mimic_add_test(test_ml_estimator Ceres::ceres opencv_imgproc opencv_imgcodecs)
mimic_add_test(test_tracker opencv_imgproc opencv_imgcodecs)
mimic_add_test(test_csv_columns)
mimic_add_test(test_v4l2_camera opencv_imgproc opencv_imgcodecs)
target_sources(test_v4l2_camera PRIVATE fake_v4l2_device.cc)
