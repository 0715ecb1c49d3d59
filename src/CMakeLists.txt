# The library, one target per folder. Each target's links say what its code
# may use; structure.module_dependencies (python/test_module_dependencies.py)
# checks that the includes agree. Every target is static and exported; the
# aggregate mimic::mimic links them all.
#
#   core         geometry, camera, errors, checks, bundled data, timing
#   model        meshes, the articulated model, rendering          (assimp)
#   tracking     the seed's method: initialise, points, estimator, tracker (Ceres;
#                OpenCV features2d, calib3d: keypoints to re-acquire a lost track)
#   io           frame sources, V4L2 camera, live source, writers (libv4l2)
#   calibration  camera calibration from chessboard views     (OpenCV calib3d)
#   synthetic    rendered sequences with ground truth
#   robot        URDF robots, kinematics, retargeting    (urdfdom, Ceres)
#   teleop       robot commands: the teleoperator, their speed limits and lost-track
#                policy, the UDP stream (sockets), ROS 2 over DDS (Cyclone DDS)
#   ui           windows: display checks, a window, clicking the joints (OpenCV highgui)
#   commands     each command's program (the apps' mains are one line)    (CLI11)

# Project-internal headers (src/core/text_format.h, src/core/yaml_io.h,
# src/core/markup_checks.h, src/core/image_header.h, src/core/write_file.h,
# src/tracking/intensity_residual.h):
# for the library's own sources and tests.
add_library(mimic_internal INTERFACE)
target_include_directories(mimic_internal INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>)

set(MIMIC_MODULES)
function(mimic_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(mimic_${name} STATIC ${ARG_SOURCES})
  add_library(mimic::${name} ALIAS mimic_${name})
  set_target_properties(mimic_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME mimic_${name})
  target_include_directories(mimic_${name} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(mimic_${name} PUBLIC ${ARG_PUBLIC}
    PRIVATE ${ARG_PRIVATE} $<BUILD_INTERFACE:mimic_internal> $<BUILD_INTERFACE:mimic_warnings>)
  set(MIMIC_MODULES ${MIMIC_MODULES} mimic_${name} PARENT_SCOPE)
endfunction()

mimic_module(core
  SOURCES core/camera.cc core/check.cc core/data_files.cc core/geometry.cc core/image_header.cc
          core/markup_checks.cc core/write_file.cc core/yaml_io.cc
  PUBLIC Eigen3::Eigen opencv_core Ceres::ceres)  # geometry.h: Ceres' rotation.h
# Where the bundled data is found at run time (data_files.h): installed as
# share/mimic, beside bin/ wherever the prefix is, or the source tree's data/.
file(RELATIVE_PATH MIMIC_DATA_RELATIVE_TO_BIN
  ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_DATADIR}/mimic)
set_property(SOURCE core/data_files.cc APPEND PROPERTY COMPILE_DEFINITIONS
  MIMIC_VERSION="${PROJECT_VERSION}"
  MIMIC_DATA_RELATIVE_TO_BIN="${MIMIC_DATA_RELATIVE_TO_BIN}"
  MIMIC_INSTALL_DATA_DIR="${CMAKE_INSTALL_FULL_DATADIR}/mimic"
  MIMIC_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

mimic_module(model
  SOURCES model/mesh.cc model/model.cc model/render.cc
  PUBLIC mimic_core
  PRIVATE assimp::assimp opencv_imgproc Threads::Threads)

mimic_module(tracking
  SOURCES tracking/image_pyramid.cc tracking/initialize.cc tracking/observation_points.cc tracking/motion_blur.cc
          tracking/joint_uncertainty.cc tracking/keypoint_map.cc tracking/ml_estimator.cc
          tracking/tracker.cc
  PUBLIC mimic_core mimic_model
  PRIVATE Ceres::ceres opencv_imgproc opencv_features2d opencv_calib3d)

if(MIMIC_WITH_V4L2)
  set(mimic_v4l2_device io/system_v4l2_device.cc)
  set(mimic_v4l2_library PkgConfig::LIBV4L2)
else()
  set(mimic_v4l2_device io/system_v4l2_device_absent.cc)
  set(mimic_v4l2_library)
endif()
mimic_module(io
  SOURCES io/frame_source.cc io/live_source.cc io/v4l2_camera.cc ${mimic_v4l2_device} io/writers.cc
  PUBLIC mimic_core mimic_tracking Threads::Threads
  PRIVATE ${mimic_v4l2_library} opencv_imgproc opencv_imgcodecs opencv_videoio)

mimic_module(calibration
  SOURCES calibration/calibration.cc
  PUBLIC mimic_core mimic_io
  PRIVATE opencv_calib3d opencv_imgproc)

mimic_module(synthetic
  SOURCES synthetic/synthetic.cc synthetic/motion_capture.cc synthetic/image_effects.cc
          synthetic/camera_placement.cc
  PUBLIC mimic_core mimic_model
  PRIVATE mimic_tracking mimic_io assimp::assimp opencv_imgproc opencv_imgcodecs opencv_videoio
          Threads::Threads)

mimic_module(ui
  SOURCES ui/click_init.cc ui/click_window.cc ui/display.cc ui/window.cc
  PUBLIC mimic_core mimic_model mimic_tracking
  PRIVATE mimic_io opencv_highgui opencv_imgproc)

set(mimic_command_links mimic_core mimic_model mimic_tracking mimic_io mimic_calibration
  mimic_synthetic mimic_ui)
if(MIMIC_WITH_ROBOT)
  mimic_module(robot
    SOURCES robot/robot.cc robot/retarget.cc robot/robot_view.cc
    PUBLIC mimic_core mimic_model
    PRIVATE PkgConfig::URDFDOM Ceres::ceres opencv_imgproc)
  if(MIMIC_WITH_DDS)
    # ROS 2's message types for DDS, generated from their IDL (the C that idlc
    # writes). -t: no XTypes type information, as rmw_cyclonedds sends none,
    # so that endpoints match by type name as they do with ROS 2 nodes.
    set(mimic_idl ${CMAKE_CURRENT_SOURCE_DIR}/teleop/ros2/joint_state.idl)
    set(mimic_idl_dir ${PROJECT_BINARY_DIR}/generated/ros2)
    add_custom_command(
      OUTPUT ${mimic_idl_dir}/joint_state.c ${mimic_idl_dir}/joint_state.h
      COMMAND ${CMAKE_COMMAND} -E make_directory ${mimic_idl_dir}
      COMMAND ${MIMIC_IDLC} -t -Wno-implicit-extensibility -o ${mimic_idl_dir} ${mimic_idl}
      DEPENDS ${mimic_idl}
      COMMENT "idlc: ROS 2 message types")
    set(mimic_ros2 teleop/ros2_dds.cc ${mimic_idl_dir}/joint_state.c)
  else()
    set(mimic_ros2 teleop/ros2_absent.cc)
  endif()
  mimic_module(teleop
    SOURCES teleop/command_safety.cc teleop/command_stream.cc teleop/ros2.cc ${mimic_ros2}
            teleop/teleoperation.cc
    PUBLIC mimic_core mimic_robot mimic_tracking)
  if(MIMIC_WITH_DDS)
    target_include_directories(mimic_teleop PRIVATE $<BUILD_INTERFACE:${mimic_idl_dir}>)
    target_link_libraries(mimic_teleop PRIVATE CycloneDDS::ddsc)
  endif()
  list(APPEND mimic_command_links mimic_robot mimic_teleop)
endif()

mimic_module(commands
  SOURCES commands/command_line.cc commands/track_session.cc commands/track_command.cc
          commands/calibrate_command.cc commands/synth_command.cc
  PUBLIC ${mimic_command_links}
  PRIVATE CLI11::CLI11)
if(MIMIC_WITH_ROBOT)
  target_sources(mimic_commands PRIVATE commands/robot_command.cc)
endif()
target_compile_definitions(mimic_commands PRIVATE MIMIC_WITH_ROBOT=$<BOOL:${MIMIC_WITH_ROBOT}>)

# Everything, for users of the installed package (find_package(mimic), mimic::mimic).
add_library(mimic INTERFACE)
add_library(mimic::mimic ALIAS mimic)
target_link_libraries(mimic INTERFACE ${MIMIC_MODULES})
set(MIMIC_MODULES ${MIMIC_MODULES} PARENT_SCOPE)
