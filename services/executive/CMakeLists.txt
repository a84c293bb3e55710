# frontel-executive: the NBV task. So far its motion pieces: IK for camera
# poses, FCL collision checking, OMPL RRT-Connect planning and time
# parametrisation of joint paths.
find_package(fcl REQUIRED)
find_package(octomap REQUIRED)
find_package(ompl REQUIRED)
add_library(frontel_executive_motion ik.cc time_parametrization.cc collision_checker.cc planner.cc)
frontel_target_defaults(frontel_executive_motion)
target_include_directories(frontel_executive_motion PUBLIC "${PROJECT_SOURCE_DIR}" ${OCTOMAP_INCLUDE_DIRS}
  PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(frontel_executive_motion PUBLIC frontel::robot ${OCTOMAP_LIBRARIES} PRIVATE fcl ${OMPL_LIBRARIES})
