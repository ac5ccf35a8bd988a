# Writes skillspace_version.h with the source tree's git revision ("<12 hex>[-dirty]", or "unknown"
# outside git). Run at configure time and again at every build (target skillspace_revision), so a
# run's manifest.json names the commit the binary was built from, not the one CMake was configured at.
# configure_file rewrites the header only when the text changes: an unchanged revision rebuilds nothing.
#   cmake -DSOURCE_DIR=... -DOUTPUT=.../skillspace_version.h -DPROJECT_VERSION=x.y.z -P git_revision.cmake
execute_process(COMMAND git describe --always --dirty --abbrev=12 WORKING_DIRECTORY ${SOURCE_DIR}
                OUTPUT_VARIABLE SKILLSPACE_GIT_REVISION OUTPUT_STRIP_TRAILING_WHITESPACE
                ERROR_QUIET RESULT_VARIABLE _git_rc)
if(NOT _git_rc EQUAL 0 OR SKILLSPACE_GIT_REVISION STREQUAL "")
  set(SKILLSPACE_GIT_REVISION "unknown")
endif()
configure_file(${SOURCE_DIR}/cmake/version.h.in ${OUTPUT} @ONLY)
