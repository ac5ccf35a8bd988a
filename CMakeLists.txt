# skillspace: learning robot skill embeddings in Simbody (Hausman et al., ICLR 2018).
# One library per module; dependencies point one way:
#   experiments -> {agent, dynamics, analysis, reports}; agent -> dynamics; analysis -> agent.
cmake_minimum_required(VERSION 3.22)
project(skillspace VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Simbody 3.7's headers do not compile as C++20 (ambiguous operator== in ContactGeometry.h).
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

option(SKILLSPACE_NATIVE "Compile with -march=native (off: a portable binary)" ON)
option(SKILLSPACE_BUILD_TESTS "Build the GoogleTest suites" ON)
set(SKILLSPACE_SANITIZE "" CACHE STRING "Sanitizers, e.g. address,undefined or thread (empty: none)")

include(GNUInstallDirs)

find_package(Simbody REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(SUNDIALS REQUIRED COMPONENTS cvode nvecserial)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

set(SKILLSPACE_COMPILE_OPTIONS -Wall -Wextra -Wno-deprecated-declarations)
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  list(APPEND SKILLSPACE_COMPILE_OPTIONS -O3)
endif()
if(SKILLSPACE_NATIVE)
  list(APPEND SKILLSPACE_COMPILE_OPTIONS -march=native)
endif()
if(SKILLSPACE_SANITIZE)
  add_compile_options(-fsanitize=${SKILLSPACE_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${SKILLSPACE_SANITIZE})
endif()

# The git revision goes into every run's manifest.json.
execute_process(COMMAND git rev-parse --short=12 HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE SKILLSPACE_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE _git_rc)
if(NOT _git_rc EQUAL 0)
  set(SKILLSPACE_GIT_REVISION "unknown")
endif()
configure_file(cmake/version.h.in ${CMAKE_BINARY_DIR}/generated/skillspace_version.h @ONLY)

# skillspace_module(NAME DIR DEPS...): a static library of every .cpp in DIR.
function(skillspace_module name dir)
  file(GLOB _sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${dir}/*.cpp)
  file(GLOB _headers CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${dir}/*.h)
  add_library(${name} STATIC ${_sources} ${_headers})
  add_library(skillspace::${name} ALIAS ${name})
  target_include_directories(${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>
    $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/skillspace>)
  target_compile_options(${name} PRIVATE ${SKILLSPACE_COMPILE_OPTIONS})
  target_link_libraries(${name} PUBLIC ${ARGN})
  install(FILES ${_headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/skillspace/${dir})
endfunction()

skillspace_module(skillspace_reports reports)
skillspace_module(skillspace_dynamics dynamics
  Eigen3::Eigen ${Simbody_LIBRARIES} NLopt::nlopt)
target_include_directories(skillspace_dynamics SYSTEM PUBLIC ${Simbody_INCLUDE_DIR})
skillspace_module(skillspace_agent agent skillspace_dynamics Eigen3::Eigen NLopt::nlopt Threads::Threads)
skillspace_module(skillspace_analysis analysis skillspace_agent)
skillspace_module(skillspace_experiments experiments
  skillspace_agent skillspace_dynamics skillspace_analysis skillspace_reports
  tomlplusplus::tomlplusplus CLI11::CLI11)

add_executable(skillspace experiments/main/skillspace_main.cpp)
target_compile_options(skillspace PRIVATE ${SKILLSPACE_COMPILE_OPTIONS})
target_link_libraries(skillspace PRIVATE skillspace_experiments)
set_target_properties(skillspace PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

if(SKILLSPACE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# --- install: libraries, headers and a CMake package config for find_package(skillspace) ---
set(_targets skillspace_reports skillspace_dynamics skillspace_agent skillspace_analysis skillspace_experiments)
install(TARGETS ${_targets} skillspace EXPORT skillspaceTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${CMAKE_BINARY_DIR}/generated/skillspace_version.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/skillspace)
install(EXPORT skillspaceTargets NAMESPACE skillspace::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/skillspace)
include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/skillspaceConfig.cmake.in
  ${CMAKE_BINARY_DIR}/skillspaceConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/skillspace)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/skillspaceConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/skillspaceConfig.cmake ${CMAKE_BINARY_DIR}/skillspaceConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/skillspace)
