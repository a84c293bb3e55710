# frontel_add_test(<name> SOURCES <src>... [LIBS <lib>...] LABELS <label>...
#                  [ARGS <arg>...] [TIMEOUT <s>])
#
# The one way tests are registered. Labels (./frontel test LABEL):
#   unit  in-process, LCM on memq:// only
#   gl    needs EGL (passes on Mesa llvmpipe)
#   bus   several processes on udpm://, always inside `frontel isolated`
#         (the test binary runs through scripts/isolated.sh and refuses to run
#         anywhere else)
#   slow  takes more than a few seconds
#   chaos the short chaos run: not in the default `./frontel test` (it is
#         flaky, see README "Threat model"); `./frontel test chaos` runs it
# Unit and gl tests get LCM_DEFAULT_URL=memq:// so nothing reaches a network.
function(frontel_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SOURCES;LIBS;LABELS;ARGS" ${ARGN})
  if(NOT ARG_LABELS)
    message(FATAL_ERROR "frontel_add_test(${name}): LABELS is required")
  endif()
  add_executable(${name} ${ARG_SOURCES})
  frontel_target_defaults(${name})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gmock frontel_test_main)
  if("bus" IN_LIST ARG_LABELS)
    add_test(NAME ${name}
             COMMAND ${PROJECT_SOURCE_DIR}/scripts/isolated.sh $<TARGET_FILE:${name}> ${ARG_ARGS})
  else()
    add_test(NAME ${name} COMMAND ${name} ${ARG_ARGS})
    set_property(TEST ${name} APPEND PROPERTY ENVIRONMENT "LCM_DEFAULT_URL=memq://")
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  set_tests_properties(${name} PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT})
  set_property(TEST ${name} APPEND PROPERTY ENVIRONMENT
               "FRONTEL_SOURCE_DIR=${PROJECT_SOURCE_DIR}" "FRONTEL_BINARY_DIR=${PROJECT_BINARY_DIR}")
endfunction()
