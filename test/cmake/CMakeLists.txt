# The build refuses a .lcm file that lcmtypes/CMakeLists.txt does not list:
# configure a small project over our own lcmtypes/ that lists only pose_t.
add_test(NAME unlisted_lcm_type_fails_configure
         COMMAND ${CMAKE_COMMAND} -S ${CMAKE_CURRENT_SOURCE_DIR}/unlisted_lcm
                 -B ${CMAKE_CURRENT_BINARY_DIR}/unlisted_lcm
                 -DFRONTEL_CMAKE_DIR=${PROJECT_SOURCE_DIR}/cmake
                 -DFRONTEL_LCMTYPES_DIR=${PROJECT_SOURCE_DIR}/lcmtypes)
set_tests_properties(unlisted_lcm_type_fails_configure PROPERTIES LABELS unit TIMEOUT 60
  PASS_REGULAR_EXPRESSION "is not listed in t's TYPES")

# The build refuses an algorithm library that links LCM, naming the chain
# (cmake/FrontelArchitecture.cmake), and a KNOWN_LCM exception that no
# longer links it.
add_test(NAME algorithm_library_linking_lcm_fails_configure
         COMMAND ${CMAKE_COMMAND} -S ${CMAKE_CURRENT_SOURCE_DIR}/algorithm_lcm
                 -B ${CMAKE_CURRENT_BINARY_DIR}/algorithm_lcm
                 -DFRONTEL_CMAKE_DIR=${PROJECT_SOURCE_DIR}/cmake)
set_tests_properties(algorithm_library_linking_lcm_fails_configure PROPERTIES LABELS unit TIMEOUT 60
  PASS_REGULAR_EXPRESSION "algorithm library core links LCM through core -> codec -> wire -> fake_lcm.*stale no longer links LCM")
