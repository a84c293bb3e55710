# frontel-sim: the simulated robot controller and camera.

# The arm: trajectory validation and following, ground-truth contact check.
find_package(Bullet MODULE REQUIRED)  # CMake's FindBullet: absolute paths, single precision
add_library(frontel_sim_arm arm_driver.cc contact_checker.cc)
frontel_target_defaults(frontel_sim_arm)
target_include_directories(frontel_sim_arm PUBLIC "${PROJECT_SOURCE_DIR}" PRIVATE ${BULLET_INCLUDE_DIRS})
target_link_libraries(frontel_sim_arm PUBLIC frontel::robot PRIVATE ${BULLET_LIBRARIES})
