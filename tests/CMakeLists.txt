# One executable per tests/<unit>_test.cpp. The label comes from the name:
# *_integration_test.cpp -> integration, *_slow_test.cpp -> slow, anything else -> unit.
find_package(GTest REQUIRED)
include(GoogleTest)
# The CVODE reference integrator runs as its own process: see tests/tools/cvode_point_mass.cpp.
add_executable(cvode_point_mass tools/cvode_point_mass.cpp)
target_link_libraries(cvode_point_mass PRIVATE SUNDIALS::cvode SUNDIALS::nvecserial)

file(GLOB _tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(_src ${_tests})
  get_filename_component(_name ${_src} NAME_WE)
  if(_name MATCHES "_integration_test$")
    set(_label integration)
  elseif(_name MATCHES "_slow_test$")
    set(_label slow)
  else()
    set(_label unit)
  endif()
  add_executable(${_name} ${_src})
  target_compile_options(${_name} PRIVATE ${SKILLSPACE_COMPILE_OPTIONS})
  target_link_libraries(${_name} PRIVATE skillspace_experiments GTest::gtest_main)
  target_compile_definitions(${_name} PRIVATE
    SKILLSPACE_BINARY="$<TARGET_FILE:skillspace>" SKILLSPACE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    SKILLSPACE_CVODE_REFERENCE="$<TARGET_FILE:cvode_point_mass>")
  add_dependencies(${_name} skillspace cvode_point_mass)
  gtest_discover_tests(${_name} PROPERTIES LABELS ${_label} DISCOVERY_TIMEOUT 60)
endforeach()

# The SLURM job-array sweep on a real one-node SLURM on localhost (tests/slurm/run_slurm_test.sh; needs root).
add_test(NAME slurm_sweep COMMAND bash ${CMAKE_SOURCE_DIR}/tests/slurm/run_slurm_test.sh $<TARGET_FILE:skillspace>)
set_tests_properties(slurm_sweep PROPERTIES LABELS integration TIMEOUT 300)
# The manipulation pipeline (experiments/scripts/manipulation_slurm.sh) on the same kind of one-node SLURM.
add_test(NAME slurm_manipulation COMMAND bash ${CMAKE_SOURCE_DIR}/tests/slurm/run_manipulation_slurm_test.sh $<TARGET_FILE:skillspace>)
set_tests_properties(slurm_manipulation PROPERTIES LABELS integration TIMEOUT 600)
