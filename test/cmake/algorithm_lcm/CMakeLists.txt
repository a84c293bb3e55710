# A small project the architecture check must refuse: an algorithm library
# reaching a stand-in for LCM through a PRIVATE link of a static library
# ($<LINK_ONLY:...>) and an alias. test/cmake/CMakeLists.txt expects the
# configure to fail naming the whole chain.
cmake_minimum_required(VERSION 3.16)
project(algorithm_lcm NONE)
list(APPEND CMAKE_MODULE_PATH "${FRONTEL_CMAKE_DIR}")
set(FRONTEL_LCM_TARGETS fake_lcm)
include(FrontelArchitecture)

add_library(fake_lcm INTERFACE)
add_library(wire STATIC IMPORTED)  # a static library: its PRIVATE links become $<LINK_ONLY:...>
add_library(codec INTERFACE)
target_link_libraries(codec INTERFACE wire)
set_target_properties(wire PROPERTIES INTERFACE_LINK_LIBRARIES "$<LINK_ONLY:fake_lcm>")
add_library(frontel::codec ALIAS codec)
add_library(core INTERFACE)
target_link_libraries(core INTERFACE frontel::codec)
frontel_algorithm_library(core)

add_library(clean INTERFACE)  # an algorithm without LCM: passes
frontel_algorithm_library(clean)
add_library(stale INTERFACE)  # a known edge that is gone: refused too
frontel_algorithm_library(stale KNOWN_LCM "was fixed")

frontel_check_algorithm_libraries()
