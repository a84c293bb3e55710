# Bounded decoding of LCM messages (README.md): the generator that writes each
# type's pre-decode check from its .lcm file, and the header the checks use.
add_executable(frontel_lcm_check_gen lcm_check_gen.cc)
frontel_target_defaults(frontel_lcm_check_gen)

add_library(frontel_wire INTERFACE)
target_include_directories(frontel_wire INTERFACE "${CMAKE_CURRENT_SOURCE_DIR}/include")
# A build tool, not one of frontel's programs: it stays out of bin/.
set_target_properties(frontel_lcm_check_gen PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}")
