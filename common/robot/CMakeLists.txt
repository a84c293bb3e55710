# libfrontel_robot: the arm from its URDF (urdfdom -> KDL chain), limits,
# forward kinematics, link collision primitives. Shared by frontel-sim,
# frontel-sensor and frontel-executive.
find_package(orocos_kdl REQUIRED)
find_package(urdfdom REQUIRED PATHS /usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/urdfdom/cmake)
add_library(frontel_robot src/robot_model.cc)
add_library(frontel::robot ALIAS frontel_robot)
frontel_target_defaults(frontel_robot)
target_include_directories(frontel_robot PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include" ${orocos_kdl_INCLUDE_DIRS})
target_link_libraries(frontel_robot PUBLIC frontel::common ${orocos_kdl_LIBRARIES} PRIVATE urdfdom::urdfdom_model)
frontel_algorithm_library(frontel_robot)
