# frontel-executive: the NBV task. So far its motion pieces: IK for camera
# poses and time parametrisation of joint paths.
add_library(frontel_executive_motion ik.cc time_parametrization.cc)
frontel_target_defaults(frontel_executive_motion)
target_include_directories(frontel_executive_motion PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(frontel_executive_motion PUBLIC frontel::robot)
