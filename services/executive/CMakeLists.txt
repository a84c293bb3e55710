# frontel-executive: the NBV task.
#   frontel_executive          include/ + src/ (no bus): the NBV loop and its ports (nbv_loop.h,
#                              nbv_ports.h), the task file, IK for camera poses, FCL collision
#                              checking, OMPL RRT-Connect (ArmMotion: the real plan port), time
#                              parametrisation, the order candidates are tried in, saved progress
#   frontel_executive_service  service/: the loop's ports on the bus, the executive's config, the report
#   frontel-executive          main.cc
find_package(fcl REQUIRED)
find_package(octomap REQUIRED)
find_package(ompl REQUIRED)
find_package(nlohmann_json REQUIRED)
add_library(frontel_executive src/ik.cc src/kdl_linkage.cc src/time_parametrization.cc src/collision_checker.cc
                              src/planner.cc src/arm_motion.cc src/candidate_order.cc src/task_progress.cc
                              src/task_spec.cc src/nbv_loop.cc)
frontel_target_defaults(frontel_executive)
target_include_directories(frontel_executive PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include" ${OCTOMAP_INCLUDE_DIRS}
  PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(frontel_executive PUBLIC frontel::robot ${OCTOMAP_LIBRARIES} nlohmann_json::nlohmann_json
                                        PRIVATE fcl ${OMPL_LIBRARIES} ${CMAKE_DL_LIBS})
# KDL loaded ahead of OMPL in every program with the executive's library: both
# carry Eigen's SVD code, built on two Eigen layouts, and the first one loaded
# serves both (kdl_linkage.h, checked when IK starts). CMake orders shared
# libraries after the static ones that need them, so KDL (needed by
# frontel_robot) would land after OMPL; these options come before every
# library on the link line.
target_link_options(frontel_executive INTERFACE "SHELL:-Wl,--push-state,--no-as-needed -lorocos-kdl -Wl,--pop-state")
frontel_algorithm_library(frontel_executive)

add_library(frontel_executive_service service/bus_ports.cc service/nbv_task.cc service/task_config.cc
                                      service/task_report.cc)
frontel_target_defaults(frontel_executive_service)
target_include_directories(frontel_executive_service PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(frontel_executive_service
  PUBLIC frontel_executive frontel::bus nlohmann_json::nlohmann_json
  PRIVATE opencv_imgproc opencv_imgcodecs)

add_executable(frontel-executive main.cc)
frontel_target_defaults(frontel-executive)
target_link_libraries(frontel-executive PRIVATE frontel_executive_service)
