# A project of someone else's that uses an installed mimic: built and run by
# tests/e2e/test_install.py against a copy installed in a temporary prefix.
cmake_minimum_required(VERSION 3.20)
project(mimic_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)

find_package(mimic 0.1 REQUIRED)
add_executable(mimic_consumer consumer.cc)
target_link_libraries(mimic_consumer PRIVATE mimic::mimic)
target_compile_definitions(mimic_consumer PRIVATE MIMIC_INSTALLED_DATA_DIR="${mimic_DATA_DIR}")
