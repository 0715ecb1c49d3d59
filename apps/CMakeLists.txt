add_executable(mimic-synth mimic_synth.cc)
target_link_libraries(mimic-synth PRIVATE mimic::mimic mimic_warnings)

# mimic-track's program as a library: the camera tests link it with a fake camera.
add_library(mimic_track_app STATIC track_app.cc)
target_include_directories(mimic_track_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mimic_track_app PUBLIC mimic::mimic PRIVATE mimic_warnings opencv_highgui opencv_imgproc)
add_executable(mimic-track mimic_track.cc)
target_link_libraries(mimic-track PRIVATE mimic_track_app mimic_warnings)

add_executable(mimic-robot mimic_robot.cc)
target_link_libraries(mimic-robot PRIVATE mimic::mimic mimic_warnings opencv_highgui)

# mimic-calibrate's program as a library too, for the fake-camera test (fake_camera_calibrate).
add_library(mimic_calibrate_app STATIC calibrate_app.cc)
target_include_directories(mimic_calibrate_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(mimic_calibrate_app PUBLIC mimic::mimic PRIVATE mimic_warnings opencv_highgui CLI11::CLI11)
add_executable(mimic-calibrate mimic_calibrate.cc)
target_link_libraries(mimic-calibrate PRIVATE mimic_calibrate_app mimic::mimic mimic_warnings opencv_highgui CLI11::CLI11)
