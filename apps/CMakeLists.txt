# The commands: each main is one line; the programs are the library's
# (src/commands), where the tests drive them too.
foreach(command track synth calibrate)
  add_executable(mimic-${command} mimic_${command}.cc)
  target_link_libraries(mimic-${command} PRIVATE mimic::commands mimic_warnings)
endforeach()
if(MIMIC_WITH_ROBOT)
  add_executable(mimic-robot mimic_robot.cc)
  target_link_libraries(mimic-robot PRIVATE mimic::commands mimic_warnings)
endif()
