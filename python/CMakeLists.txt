# The Python-run tests: the analysis package's (tests/analysis), the commands'
# end to end (tests/e2e), both through pytest, and the benchmark sequences
# checked and scored by the analysis commands themselves (check_sequence.py,
# evaluate.py). Everything runs under ${MIMIC_PYTHON} (Debian's interpreter, the
# one that sees python3-numpy, -matplotlib, -opencv and -pytest). Paths are
# passed as arguments, never taken from the working directory.

set(MIMIC_PY_DIR ${CMAKE_CURRENT_SOURCE_DIR})
set(MIMIC_PYTEST_DIR ${PROJECT_SOURCE_DIR}/tests)
set(MIMIC_DATA_DIR ${PROJECT_SOURCE_DIR}/data)
# Later issues (tracking tests) reuse these folders through the fixtures below.
set(MIMIC_SEQUENCE_DIR ${CMAKE_BINARY_DIR}/sequences)

# mimic_add_pytest(NAME FILE [OPTION=VALUE...]): ctest's NAME runs pytest on
# tests/FILE with conftest.py's options (always --option=value: a separate
# value would count as a path for pytest's rootdir). Its files go to
# tmp/NAME here, removed when every test passed; no test collected (exit 5)
# fails like any other non-zero exit.
function(mimic_add_pytest name file)
  add_test(NAME ${name}
    COMMAND ${MIMIC_PYTHON} -m pytest -c ${MIMIC_PYTEST_DIR}/pytest.ini ${MIMIC_PYTEST_DIR}/${file}
            --basetemp=${CMAKE_CURRENT_BINARY_DIR}/tmp/${name} ${ARGN})
endfunction()

mimic_add_pytest(python.mimic_csv analysis/test_csv_files.py)
set_tests_properties(python.mimic_csv PROPERTIES TIMEOUT 60 LABELS python)

mimic_add_pytest(synth.cli e2e/test_synth_cli.py
  --mimic-synth=$<TARGET_FILE:mimic-synth> --data=${MIMIC_DATA_DIR})
set_tests_properties(synth.cli PROPERTIES TIMEOUT 300 LABELS "python;synth")

# mimic_add_sequence(NAME FRAMES [check_sequence.py options...]):
# synth.NAME.generate renders data/scenarios/NAME.yaml into
# ${MIMIC_SEQUENCE_DIR}/NAME as fixture NAME_sequence; synth.NAME.check
# validates the folder (frame count as the scenario states it, plus ARGN).
function(mimic_add_sequence name frames)
  set(dir ${MIMIC_SEQUENCE_DIR}/${name})
  add_test(NAME synth.${name}.generate
    COMMAND $<TARGET_FILE:mimic-synth> ${MIMIC_DATA_DIR}/scenarios/${name}.yaml -o ${dir})
  set_tests_properties(synth.${name}.generate PROPERTIES
    FIXTURES_SETUP ${name}_sequence TIMEOUT 180 LABELS synth)
  add_test(NAME synth.${name}.check
    COMMAND ${MIMIC_PYTHON} ${MIMIC_PY_DIR}/check_sequence.py ${dir}
            --expect-frames ${frames} ${ARGN})
  set_tests_properties(synth.${name}.check PROPERTIES
    FIXTURES_REQUIRED ${name}_sequence TIMEOUT 120 LABELS "python;synth")
endfunction()

# The seed's benchmark: its stated frame-to-frame maxima (cm, px) per joint.
mimic_add_sequence(seed_arm 400
  --expect-max shoulder=0.5,2.22 elbow=1.15,4.95 wrist=1.89,9.15 --tolerance 0.10)
mimic_add_sequence(wave_noisy 300)
mimic_add_sequence(reach_hand 300)

# evaluate.py (tracker output against ground truth) on a hand-made fixture.
# The RIHS01 type hash mimic announces on ROS 2 topics, recomputed.
mimic_add_pytest(python.ros2_type_hash analysis/test_ros2_type_hash.py --source=${PROJECT_SOURCE_DIR})
set_tests_properties(python.ros2_type_hash PROPERTIES TIMEOUT 60 LABELS python)

mimic_add_pytest(python.robustness analysis/test_robustness.py)
set_tests_properties(python.robustness PROPERTIES TIMEOUT 60 LABELS python)

# The robustness benchmark's quick subset: 100 frames of three real-motion
# scenarios (slow punches, real-speed jumps, every image effect), generated,
# tracked and scored by python/robustness.py; the whole benchmark is the
# README's command.
add_test(NAME robustness.quick
  COMMAND ${MIMIC_PYTHON} ${PROJECT_SOURCE_DIR}/python/robustness.py
    --bin $<TARGET_FILE_DIR:mimic-track> --work ${CMAKE_CURRENT_BINARY_DIR}/tmp/robustness
    --frames 100 --markdown ${CMAKE_CURRENT_BINARY_DIR}/tmp/robustness/table.md
    ${MIMIC_DATA_DIR}/scenarios/real_boxing_slow.yaml
    ${MIMIC_DATA_DIR}/scenarios/real_cmu_jumps_calm.yaml
    ${MIMIC_DATA_DIR}/scenarios/real_fx_combined.yaml)
set_tests_properties(robustness.quick PROPERTIES TIMEOUT 300 LABELS "python;synth")

mimic_add_pytest(python.evaluate analysis/test_evaluate.py)
set_tests_properties(python.evaluate PROPERTIES TIMEOUT 60 LABELS python)

# generate -> track -> evaluate. track.NAME runs mimic-track on the generated
# sequence; eval.NAME compares it with the ground truth and fails above the
# limits, set a little above what the tracker measures now (README) so that a
# worse tracker fails: LIMITS are evaluate.py options. AS TEST names the
# tests after TEST instead; TRACK_ARGS, last, are mimic-track's options.
function(mimic_add_tracking name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "AS" "TRACK_ARGS")
  set(test ${name})
  if(arg_AS)
    set(test ${arg_AS})
  endif()
  set(out ${CMAKE_BINARY_DIR}/tracks/${test})
  add_test(NAME track.${test}
    COMMAND $<TARGET_FILE:mimic-track> ${MIMIC_SEQUENCE_DIR}/${name} -o ${out} --quiet
            ${arg_TRACK_ARGS})
  set_tests_properties(track.${test} PROPERTIES
    FIXTURES_REQUIRED ${name}_sequence FIXTURES_SETUP ${test}_track TIMEOUT 300 LABELS track)
  add_test(NAME eval.${test}
    COMMAND ${MIMIC_PYTHON} ${MIMIC_PY_DIR}/evaluate.py ${out} --truth ${MIMIC_SEQUENCE_DIR}/${name}
            --max-lost 0 ${arg_UNPARSED_ARGUMENTS})
  set_tests_properties(eval.${test} PROPERTIES
    FIXTURES_REQUIRED ${test}_track TIMEOUT 60 LABELS "python;track")
endfunction()

# The seed's benchmark: below the seed's own means and variances, with room
# for nothing worse than today's figures.
mimic_add_tracking(seed_arm
  --max-mean shoulder=0.25 --max-mean elbow=0.25 --max-mean wrist=0.52
  --max-var shoulder=0.003976 --max-var elbow=0.002582 --max-var wrist=0.009226)
# ... and with the joint solve (--solve joint), more accurate in depth.
mimic_add_tracking(seed_arm AS seed_arm.joint
  --max-mean shoulder=0.21 --max-mean elbow=0.17 --max-mean wrist=0.36
  --max-var shoulder=0.003976 --max-var elbow=0.002582 --max-var wrist=0.009226
  TRACK_ARGS --solve joint)
# Camera noise sigma = 2: every mean below 1 mm.
mimic_add_tracking(wave_noisy --max-mean shoulder=0.3 --max-mean elbow=0.4 --max-mean wrist=0.85)
mimic_add_tracking(reach_hand
  --max-mean shoulder=0.4 --max-mean elbow=0.55 --max-mean wrist=1.1 --max-mean fingertips=2.6)

# mimic-track's command line on a short seed_arm sequence it generates itself.
mimic_add_pytest(track.cli e2e/test_track_cli.py
  --mimic-track=$<TARGET_FILE:mimic-track> --mimic-synth=$<TARGET_FILE:mimic-synth>
  --data=${MIMIC_DATA_DIR})
set_tests_properties(track.cli PROPERTIES TIMEOUT 300 LABELS "python;track")

# plot.py and report.py on a hand-made fixture, then end to end on a short
# seed_arm sequence it generates, tracks (with an overlay) and reports on.
mimic_add_pytest(python.plot_report analysis/test_plot_report.py
  --mimic-track=$<TARGET_FILE:mimic-track> --mimic-synth=$<TARGET_FILE:mimic-synth>
  --data=${MIMIC_DATA_DIR})
set_tests_properties(python.plot_report PROPERTIES TIMEOUT 300 LABELS python)

# mimic-track --send on loopback: every frame's command arrives in order, lost
# and skipped frames hold the last good command; mimic-robot renders it.
mimic_add_pytest(robot.send_loopback e2e/test_send_loopback.py
  --mimic-track=$<TARGET_FILE:mimic-track> --mimic-robot=$<TARGET_FILE:mimic-robot>
  --sequence=${MIMIC_SEQUENCE_DIR}/seed_arm --data=${MIMIC_DATA_DIR})
set_tests_properties(robot.send_loopback PROPERTIES
  FIXTURES_REQUIRED seed_arm_sequence TIMEOUT 300 LABELS "python;robot")

# mimic-track --send ros2:TOPIC to a ROS 2 JointState subscriber of the test's
# own (and to mimic-robot --listen ros2:), over loopback-only Cyclone DDS.
if(MIMIC_WITH_DDS)
  mimic_add_pytest(robot.ros2_loopback e2e/test_ros2_loopback.py
    --mimic-track=$<TARGET_FILE:mimic-track> --mimic-robot=$<TARGET_FILE:mimic-robot>
    --ros2-listener=$<TARGET_FILE:ros2_joint_state_listener>
    --sequence=${MIMIC_SEQUENCE_DIR}/seed_arm --data=${MIMIC_DATA_DIR})
  set_tests_properties(robot.ros2_loopback PROPERTIES
    FIXTURES_REQUIRED seed_arm_sequence TIMEOUT 300 LABELS "python;robot;ros2")
endif()

# mimic-track on a fake camera playing seed_arm at 30 fps (as accurate as from
# the files: track.seed_arm), drops and latency, every camera fault; and a real
# camera when MIMIC_TEST_CAMERA names one (skipped, and said so, when it does not).
mimic_add_pytest(live.cli e2e/test_live_cli.py
  --fake-camera-track=$<TARGET_FILE:fake_camera_track> --mimic-track=$<TARGET_FILE:mimic-track>
  --sequence=${MIMIC_SEQUENCE_DIR}/seed_arm --files-track=${CMAKE_BINARY_DIR}/tracks/seed_arm)
set_tests_properties(live.cli PROPERTIES
  FIXTURES_REQUIRED "seed_arm_sequence;seed_arm_track" TIMEOUT 300 LABELS "python;live")

# --init-click and --show on a virtual display (Xvfb, xdotool): clicked joints
# start tracking like a file with the same pixels; redo, undo, Esc; q ends --show.
mimic_add_pytest(live.windows e2e/test_live_windows.py
  --fake-camera-track=$<TARGET_FILE:fake_camera_track> --sequence=${MIMIC_SEQUENCE_DIR}/seed_arm)
set_tests_properties(live.windows PROPERTIES
  FIXTURES_REQUIRED seed_arm_sequence TIMEOUT 300 LABELS "python;live")

# A fresh clone stands alone: nothing refers to a folder outside the project.
mimic_add_pytest(standalone.no_outside_paths e2e/test_standalone.py
  --source=${PROJECT_SOURCE_DIR})
set_tests_properties(standalone.no_outside_paths PROPERTIES TIMEOUT 60 LABELS python)

# The module folders keep their dependency direction (src/CMakeLists.txt).
mimic_add_pytest(structure.module_dependencies e2e/test_module_dependencies.py
  --source=${PROJECT_SOURCE_DIR})
set_tests_properties(structure.module_dependencies PROPERTIES TIMEOUT 60 LABELS python)

# cmake --install into a temporary prefix: the installed commands track from
# an empty folder with the installed data, another project builds against the
# installed library (tests/install_consumer), and cpack makes the .deb files.
mimic_add_pytest(install.package e2e/test_install.py
  --build=${CMAKE_BINARY_DIR} --cmake=${CMAKE_COMMAND} --cpack=${CMAKE_CPACK_COMMAND}
  --source=${PROJECT_SOURCE_DIR})
set_tests_properties(install.package PROPERTIES TIMEOUT 900 LABELS "python;install")

# mimic-calibrate on OpenCV's 13 chessboard photographs (opencv-doc), its command line and its
# refusals, and live through a fake camera playing the photographs.
mimic_add_pytest(calibrate.cli e2e/test_calibrate_cli.py
  --mimic-calibrate=$<TARGET_FILE:mimic-calibrate>
  --fake-camera-calibrate=$<TARGET_FILE:fake_camera_calibrate>
  --opencv-images=/usr/share/doc/opencv-doc/examples/data --data=${MIMIC_DATA_DIR})
set_tests_properties(calibrate.cli PROPERTIES TIMEOUT 300 LABELS "python;calibrate")
