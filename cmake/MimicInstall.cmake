# cmake --install: the commands, the library with its headers and CMake
# package (find_package(mimic), mimic::mimic), the bundled data under
# share/mimic and the Python analysis scripts; and CPack's .deb packages.
# Components: `runtime` (commands, data, scripts) and `dev` (library,
# headers, CMake package), one .deb each.
include(CMakePackageConfigHelpers)

set(MIMIC_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/mimic)
set(MIMIC_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/mimic)

set(mimic_commands mimic-synth mimic-track mimic-calibrate)
if(MIMIC_WITH_ROBOT)
  list(APPEND mimic_commands mimic-robot)
endif()
install(TARGETS ${mimic_commands}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)

install(DIRECTORY data/ DESTINATION ${MIMIC_INSTALL_DATADIR} COMPONENT runtime
  PATTERN readme EXCLUDE)  # the README's pictures
# The analysis commands and, beside them, the package they import.
install(PROGRAMS
    python/check_sequence.py python/evaluate.py python/mimic_csv.py python/plot.py
    python/report.py python/robustness.py python/timing.py
  DESTINATION ${MIMIC_INSTALL_DATADIR}/python COMPONENT runtime)
install(DIRECTORY python/mimic_analysis DESTINATION ${MIMIC_INSTALL_DATADIR}/python
  COMPONENT runtime FILES_MATCHING PATTERN "*.py" PATTERN __pycache__ EXCLUDE)

install(TARGETS mimic ${MIMIC_MODULES} EXPORT mimicTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/mimic ${CMAKE_CURRENT_BINARY_DIR}/generated/mimic
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT dev)
install(EXPORT mimicTargets NAMESPACE mimic:: DESTINATION ${MIMIC_INSTALL_CMAKEDIR}
  COMPONENT dev)
configure_package_config_file(cmake/mimicConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/mimicConfig.cmake
  INSTALL_DESTINATION ${MIMIC_INSTALL_CMAKEDIR}
  PATH_VARS MIMIC_INSTALL_DATADIR)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/mimicConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/mimicConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/mimicConfigVersion.cmake
  DESTINATION ${MIMIC_INSTALL_CMAKEDIR} COMPONENT dev)

# cpack -G DEB in the build folder: mimic_VERSION_amd64.deb (runtime) and
# mimic-dev_VERSION_amd64.deb. The runtime package's library dependencies
# are found by dpkg-shlibdeps from the binaries themselves.
set(CPACK_PACKAGE_NAME mimic)
set(CPACK_PACKAGE_VENDOR "mimic")
set(CPACK_PACKAGE_CONTACT "mimic developers <mimic@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY
  "Model-based 3-D arm tracker from one camera, for robot teleoperation")
set(CPACK_PACKAGE_DESCRIPTION
  "mimic estimates the 3-D motion of a person's arm from one camera by maximum-likelihood\n\
 motion estimation of an articulated model, retargets it onto a robot arm (Robonaut 2)\n\
 and streams the commands.")
set(CPACK_RESOURCE_FILE_README ${CMAKE_CURRENT_SOURCE_DIR}/README.md)
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_COMPONENTS_ALL runtime dev)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME mimic)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SHLIBDEPS ON)
# The analysis scripts' interpreter and modules.
set(CPACK_DEBIAN_RUNTIME_PACKAGE_DEPENDS "python3, python3-numpy, python3-matplotlib, python3-opencv")
set(CPACK_DEBIAN_DEV_PACKAGE_NAME mimic-dev)
# Building against the static library needs its dependencies' development files.
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS
  "mimic (= ${PROJECT_VERSION}), cmake, pkg-config, libeigen3-dev, libopencv-dev, libceres-dev, \
libassimp-dev, liburdfdom-dev, libv4l-dev, libcli11-dev")
set(CPACK_COMPONENT_RUNTIME_DESCRIPTION "mimic's commands, bundled data and analysis scripts")
set(CPACK_COMPONENT_DEV_DESCRIPTION "mimic's static library, headers and CMake package")
include(CPack)
