add_executable(mimic-synth mimic_synth.cc)
target_link_libraries(mimic-synth PRIVATE mimic::mimic mimic_warnings)
