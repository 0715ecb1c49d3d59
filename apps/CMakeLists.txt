add_executable(mimic-synth mimic_synth.cc)
target_link_libraries(mimic-synth PRIVATE mimic::mimic mimic_warnings)

add_executable(mimic-track mimic_track.cc)
target_link_libraries(mimic-track PRIVATE mimic::mimic mimic_warnings)

add_executable(mimic-robot mimic_robot.cc)
target_link_libraries(mimic-robot PRIVATE mimic::mimic mimic_warnings opencv_highgui)
