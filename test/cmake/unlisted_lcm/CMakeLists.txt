# A project whose lcmtypes folder holds a .lcm file its TYPES list omits:
# configuring it must fail (run by the unlisted_lcm_type_fails_configure test).
cmake_minimum_required(VERSION 3.25)
project(unlisted_lcm NONE)
list(APPEND CMAKE_MODULE_PATH "${FRONTEL_CMAKE_DIR}")
include(FrontelLcmTypes)
# The list check runs before anything needs LCM itself.
frontel_lcm_types(TARGET t PACKAGE frontel DIRECTORY "${FRONTEL_LCMTYPES_DIR}" TYPES pose_t)
