# frontel-executive: the NBV task.
#   frontel_executive_motion  IK for camera poses, FCL collision checking,
#                             OMPL RRT-Connect, time parametrisation (no bus)
#   frontel_executive_task    the task loop on the bus, progress, report
#   frontel-executive         the program
find_package(fcl REQUIRED)
find_package(octomap REQUIRED)
find_package(ompl REQUIRED)
find_package(nlohmann_json REQUIRED)
add_library(frontel_executive_motion ik.cc time_parametrization.cc collision_checker.cc planner.cc)
frontel_target_defaults(frontel_executive_motion)
target_include_directories(frontel_executive_motion PUBLIC "${PROJECT_SOURCE_DIR}" ${OCTOMAP_INCLUDE_DIRS}
  PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(frontel_executive_motion PUBLIC frontel::robot ${OCTOMAP_LIBRARIES} PRIVATE fcl ${OMPL_LIBRARIES})

add_library(frontel_executive_task nbv_task.cc candidate_order.cc task_config.cc task_progress.cc task_report.cc)
frontel_target_defaults(frontel_executive_task)
target_link_libraries(frontel_executive_task
  PUBLIC frontel_executive_motion nlohmann_json::nlohmann_json
  PRIVATE opencv_imgproc opencv_imgcodecs)

add_executable(frontel-executive main.cc)
frontel_target_defaults(frontel-executive)
target_link_libraries(frontel-executive PRIVATE frontel_executive_task)
