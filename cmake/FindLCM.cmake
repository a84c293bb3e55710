# FindLCM: the LCM library, headers, lcm-gen and lcm.jar.
# Debian's LCM 1.3.1 ships no CMake config, so we look for the pieces.
#
# Provides: LCM::lcm (imported library), LCM_GEN_EXECUTABLE, LCM_JAR (may be
# NOTFOUND when liblcm-java is missing), LCM_VERSION.
find_path(LCM_INCLUDE_DIR NAMES lcm/lcm.h)
find_library(LCM_LIBRARY NAMES lcm)
find_program(LCM_GEN_EXECUTABLE NAMES lcm-gen)
find_file(LCM_JAR NAMES lcm.jar PATHS /usr/share/java /usr/local/share/java NO_DEFAULT_PATH)

if(LCM_GEN_EXECUTABLE)
  execute_process(COMMAND ${LCM_GEN_EXECUTABLE} --version
                  OUTPUT_VARIABLE _lcm_gen_version OUTPUT_STRIP_TRAILING_WHITESPACE)
  string(REGEX MATCH "[0-9]+\\.[0-9]+\\.[0-9]+" LCM_VERSION "${_lcm_gen_version}")
endif()

include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(LCM
  REQUIRED_VARS LCM_LIBRARY LCM_INCLUDE_DIR LCM_GEN_EXECUTABLE
  VERSION_VAR LCM_VERSION)

if(LCM_FOUND AND NOT TARGET LCM::lcm)
  add_library(LCM::lcm UNKNOWN IMPORTED)
  set_target_properties(LCM::lcm PROPERTIES
    IMPORTED_LOCATION "${LCM_LIBRARY}"
    INTERFACE_INCLUDE_DIRECTORIES "${LCM_INCLUDE_DIR}")
endif()
mark_as_advanced(LCM_INCLUDE_DIR LCM_LIBRARY LCM_GEN_EXECUTABLE LCM_JAR)
