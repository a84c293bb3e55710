# The sanitize run's dlclose shim (keep_modules.cc): plain code, no sanitizer
# of its own, preloaded by ./frontel test --sanitize.
add_library(frontel_keep_modules SHARED keep_modules.cc)
set_target_properties(frontel_keep_modules PROPERTIES COMPILE_OPTIONS "" LINK_OPTIONS ""
                      LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/lib")
