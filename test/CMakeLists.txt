# Test harness: one helper (frontel_add_test, cmake/FrontelTesting.cmake)
# registers every test with its labels: unit, gl, bus, slow.
add_library(frontel_test_main STATIC support/test_main.cc support/test_support.cc)
target_include_directories(frontel_test_main PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(frontel_test_main PUBLIC GTest::gtest frontel::common)
frontel_target_defaults(frontel_test_main)

add_subdirectory(unit)
add_subdirectory(bus)
add_subdirectory(robot)
add_subdirectory(sim)
add_subdirectory(sensor)
add_subdirectory(java)
add_subdirectory(cmake)
