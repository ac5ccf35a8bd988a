# skillspace: learning robot skill embeddings in Simbody (Hausman et al., ICLR 2018).
# One library per module; dependencies point one way:
#   experiments -> {agent, dynamics, analysis, reports}; agent -> dynamics; analysis -> agent;
#   dynamics -> reports (scene pictures start gnuplot through reports/gnuplot.h); reports -> no other module.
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

# The instruction set decides the floats' rounding (Eigen's packets, libxsmm's kernels): docs/DESIGN.md,
# "One rounding on every CPU". native is the fastest on this CPU and rounds as this CPU's kind does;
# x86-64-v3 (AVX2+FMA) rounds alike on every CPU that runs it, and x86-64-v4 (AVX-512) on every AVX-512 CPU;
# empty is the compiler's default (SSE2).
set(SKILLSPACE_ARCH native CACHE STRING "-march of every module: native, x86-64-v3 (one rounding on every AVX2 CPU), x86-64-v4 (on every AVX-512 CPU), or empty")
option(SKILLSPACE_NATIVE "Deprecated: OFF is SKILLSPACE_ARCH empty" ON)
if(NOT SKILLSPACE_NATIVE AND SKILLSPACE_ARCH STREQUAL "native")
  set(SKILLSPACE_ARCH "")
endif()
# libxsmm's JIT picks its kernels for the CPU it runs on; a fixed target makes them the build's choice.
# auto: hsw (AVX2) with x86-64-v3, skx (AVX-512) with x86-64-v4, else the CPU's own; cpu: the CPU's own (or
# the LIBXSMM_TARGET variable).
set(SKILLSPACE_GEMM_TARGET auto CACHE STRING "libxsmm's kernel target: auto, cpu, or a libxsmm name fixed at build time (e.g. hsw)")
set(_gemm_target "${SKILLSPACE_GEMM_TARGET}")
if(_gemm_target STREQUAL "auto")
  set(_gemm_target "")
  if(SKILLSPACE_ARCH STREQUAL "x86-64-v3")
    set(_gemm_target hsw)
  elseif(SKILLSPACE_ARCH STREQUAL "x86-64-v4")
    set(_gemm_target skx)
  endif()
elseif(_gemm_target STREQUAL "cpu")
  set(_gemm_target "")
endif()
option(SKILLSPACE_BUILD_TESTS "Build the GoogleTest suites" ON)
set(SKILLSPACE_LIBXSMM AUTO CACHE STRING "libxsmm's JIT GEMM kernels for the float networks (agent/mlp.cpp): AUTO (if found), ON, OFF (Eigen)")
set_property(CACHE SKILLSPACE_LIBXSMM PROPERTY STRINGS AUTO ON OFF)
set(SKILLSPACE_SANITIZE "" CACHE STRING "Sanitizers, e.g. address,undefined or thread (empty: none)")

include(GNUInstallDirs)

find_package(Simbody REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(NLopt REQUIRED)
find_package(SUNDIALS REQUIRED COMPONENTS cvode nvecserial)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# libxsmm (Debian libxsmm-dev, static libraries): optional, Eigen is the fallback. libxsmm calls the system
# BLAS for shapes it does not JIT (agent/mlp.cpp never asks it for those), so it links against BLAS itself.
# Not libxsmmnoblas: its dgemm_/sgemm_ stand-ins would be defined in our executables and take the place of
# the BLAS that Simbody's LAPACK calls (the rail constraint's tests failed that way).
set(SKILLSPACE_LIBXSMM_LIBRARIES "")
if(NOT SKILLSPACE_LIBXSMM STREQUAL "OFF")
  find_path(LIBXSMM_INCLUDE_DIR libxsmm.h)
  find_library(LIBXSMM_LIBRARY NAMES libxsmm.a xsmm)
  find_package(BLAS)
  if(LIBXSMM_INCLUDE_DIR AND LIBXSMM_LIBRARY AND BLAS_FOUND)
    set(SKILLSPACE_LIBXSMM_LIBRARIES ${LIBXSMM_LIBRARY} ${BLAS_LIBRARIES} ${CMAKE_DL_LIBS} rt)
    message(STATUS "libxsmm: ${LIBXSMM_LIBRARY} (the float networks use its GEMM kernels)")
  elseif(SKILLSPACE_LIBXSMM STREQUAL "ON")
    message(FATAL_ERROR "SKILLSPACE_LIBXSMM=ON but libxsmm was not found (scripts/install-deps.sh installs libxsmm-dev)")
  else()
    message(STATUS "libxsmm: not found, the networks use Eigen's GEMM")
  endif()
endif()

add_compile_definitions(EIGEN_STACK_ALLOCATION_LIMIT=1048576)  # GEMM panels on the stack up to 1 MB (agent/mlp.cpp)
# -Wno-maybe-uninitialized: GCC 12 reports spurious ones inside Eigen's AVX-512 reductions.
set(SKILLSPACE_COMPILE_OPTIONS -Wall -Wextra -Wno-deprecated-declarations -Wno-maybe-uninitialized)
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  list(APPEND SKILLSPACE_COMPILE_OPTIONS -O3)
endif()
# -march changes Eigen's alignment and so its ABI: it is PUBLIC on every module, so whatever
# links skillspace (tests, the CLI, an installed consumer) is compiled the same way.
set(SKILLSPACE_PUBLIC_OPTIONS "")
if(SKILLSPACE_ARCH)
  set(SKILLSPACE_PUBLIC_OPTIONS -march=${SKILLSPACE_ARCH})
endif()
message(STATUS "skillspace: -march=${SKILLSPACE_ARCH} (empty: the compiler's default), libxsmm target '${_gemm_target}' (empty: the CPU's)")
if(SKILLSPACE_SANITIZE)
  add_compile_options(-fsanitize=${SKILLSPACE_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=${SKILLSPACE_SANITIZE})
endif()

# The git revision goes into every run's manifest.json: written now and refreshed at every build
# (cmake/git_revision.cmake), so it follows commits made after configuring.
set(_revision_args -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUTPUT=${CMAKE_BINARY_DIR}/generated/skillspace_version.h
    -DPROJECT_VERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/git_revision.cmake)
execute_process(COMMAND ${CMAKE_COMMAND} ${_revision_args})
add_custom_target(skillspace_revision ALL COMMAND ${CMAKE_COMMAND} ${_revision_args}
                  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/skillspace_version.h
                  COMMENT "git revision for manifest.json" VERBATIM)

# skillspace_module(NAME DIR DEPS...): a static library of every .cpp in DIR.
function(skillspace_module name dir)
  file(GLOB _sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${dir}/*.cpp)
  file(GLOB _headers CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${dir}/*.h)
  if(_sources)
    add_library(${name} STATIC ${_sources} ${_headers})
    set(_scope PUBLIC)
    target_compile_options(${name} PRIVATE ${SKILLSPACE_COMPILE_OPTIONS})
  else()  # a module of headers only
    add_library(${name} INTERFACE)
    set(_scope INTERFACE)
  endif()
  add_library(skillspace::${name} ALIAS ${name})
  target_compile_options(${name} ${_scope} ${SKILLSPACE_PUBLIC_OPTIONS})
  target_include_directories(${name} ${_scope}
    $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>
    $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/skillspace>)
  target_link_libraries(${name} ${_scope} ${ARGN})
  install(FILES ${_headers} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/skillspace/${dir})
endfunction()

skillspace_module(skillspace_reports reports nlohmann_json::nlohmann_json)
skillspace_module(skillspace_dynamics dynamics skillspace_reports
  Eigen3::Eigen ${Simbody_LIBRARIES} NLopt::nlopt)
target_include_directories(skillspace_dynamics SYSTEM PUBLIC $<BUILD_INTERFACE:${Simbody_INCLUDE_DIR}>)
skillspace_module(skillspace_agent agent skillspace_dynamics Eigen3::Eigen NLopt::nlopt Threads::Threads
  ${SKILLSPACE_LIBXSMM_LIBRARIES})
if(SKILLSPACE_LIBXSMM_LIBRARIES)
  target_compile_definitions(skillspace_agent PRIVATE SKILLSPACE_HAVE_LIBXSMM=1)
  if(_gemm_target)
    target_compile_definitions(skillspace_agent PRIVATE SKILLSPACE_GEMM_TARGET="${_gemm_target}")
  endif()
  target_include_directories(skillspace_agent SYSTEM PRIVATE ${LIBXSMM_INCLUDE_DIR})
endif()
skillspace_module(skillspace_analysis analysis skillspace_agent)
skillspace_module(skillspace_experiments experiments
  skillspace_agent skillspace_dynamics skillspace_analysis skillspace_reports
  tomlplusplus::tomlplusplus CLI11::CLI11)

# The studies' default configs are compiled in, so `skillspace run STUDY` works from any directory.
file(GLOB _configs CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/experiments/configs/*.toml)
set(_embedded "// Generated by CMake from experiments/configs/*.toml.\n#include <map>\n#include <string>\n")
string(APPEND _embedded "namespace skillspace::experiments {\nconst std::map<std::string, std::string>& embeddedConfigs() {\n")
string(APPEND _embedded "  static const std::map<std::string, std::string> configs = {\n")
foreach(_cfg ${_configs})
  get_filename_component(_cfg_name ${_cfg} NAME_WE)
  configure_file(${_cfg} ${CMAKE_BINARY_DIR}/configs/${_cfg_name}.toml COPYONLY)
  file(READ ${_cfg} _cfg_text)
  string(APPEND _embedded "    {\"${_cfg_name}\", R\"skillspace_toml(${_cfg_text})skillspace_toml\"},\n")
endforeach()
# Presets (experiments/configs/presets/*.toml), keyed "presets/<name>": a config section takes one with
# `preset = "<name>"` (experiments/config_io.h).
file(GLOB _presets CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/experiments/configs/presets/*.toml)
foreach(_cfg ${_presets})
  get_filename_component(_cfg_name ${_cfg} NAME_WE)
  file(READ ${_cfg} _cfg_text)
  string(APPEND _embedded "    {\"presets/${_cfg_name}\", R\"skillspace_toml(${_cfg_text})skillspace_toml\"},\n")
endforeach()
string(APPEND _embedded "  };\n  return configs;\n}\n}  // namespace skillspace::experiments\n")
file(WRITE ${CMAKE_BINARY_DIR}/generated/embedded_configs.cpp.new "${_embedded}")
configure_file(${CMAKE_BINARY_DIR}/generated/embedded_configs.cpp.new ${CMAKE_BINARY_DIR}/generated/embedded_configs.cpp COPYONLY)
target_sources(skillspace_experiments PRIVATE ${CMAKE_BINARY_DIR}/generated/embedded_configs.cpp)
add_dependencies(skillspace_experiments skillspace_revision)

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
