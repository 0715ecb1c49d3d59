# libFuzzer targets for every parser of user input (-DMIMIC_FUZZ=ON, clang;
# the top-level CMakeLists.txt compiles everything with
# -fsanitize=fuzzer-no-link,address,undefined in that mode). run.sh runs one
# for a fixed time; ctest (fuzz.*) replays each over its seeds and regressions.
set(MIMIC_FUZZ_RUN ${CMAKE_CURRENT_SOURCE_DIR}/run.sh)

add_library(mimic_fuzz_support STATIC fuzz_support.cc)
target_link_libraries(mimic_fuzz_support PUBLIC mimic::core PRIVATE mimic_warnings)
target_compile_definitions(mimic_fuzz_support PUBLIC
  MIMIC_FUZZ_DATA_DIR="${PROJECT_SOURCE_DIR}/data")

# target: the library it fuzzes
set(mimic_fuzz_targets camera:mimic_core model:mimic_model init:mimic_tracking
  scenario:mimic_synthetic mesh:mimic_model)
if(MIMIC_WITH_ROBOT)
  list(APPEND mimic_fuzz_targets robot:mimic_robot command:mimic_teleop)
endif()

foreach(entry IN LISTS mimic_fuzz_targets)
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 0 name)
  list(GET parts 1 library)
  add_executable(fuzz_${name} fuzz_${name}.cc)
  target_link_libraries(fuzz_${name} PRIVATE mimic_fuzz_support ${library} mimic_warnings)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  add_test(NAME fuzz.${name} COMMAND ${MIMIC_FUZZ_RUN} --replay ${name})
  set_tests_properties(fuzz.${name} PROPERTIES TIMEOUT 300 LABELS fuzz
    ENVIRONMENT "MIMIC_FUZZ_BIN=$<TARGET_FILE_DIR:fuzz_${name}>;MIMIC_FUZZ_WORK=${CMAKE_BINARY_DIR}/fuzz")
  # cmake --build BUILD --target fuzz-run-NAME: a 10-minute run (run.sh NAME 600).
  add_custom_target(fuzz-run-${name}
    COMMAND ${CMAKE_COMMAND} -E env MIMIC_FUZZ_BIN=$<TARGET_FILE_DIR:fuzz_${name}>
            MIMIC_FUZZ_WORK=${CMAKE_BINARY_DIR}/fuzz ${MIMIC_FUZZ_RUN} ${name} 600
    DEPENDS fuzz_${name} USES_TERMINAL)
endforeach()

# cmake --build BUILD --target fuzzers: the fuzzers and only what they link (not the apps, the
# commands, the windows or calibration), as CI builds them.
set(mimic_fuzzers)
foreach(entry IN LISTS mimic_fuzz_targets)
  string(REPLACE ":" ";" parts ${entry})
  list(GET parts 0 name)
  list(APPEND mimic_fuzzers fuzz_${name})
endforeach()
add_custom_target(fuzzers DEPENDS ${mimic_fuzzers})
