# frontel-sim: the simulated camera (common/sim_world's renderer and a noise
# model), the scene generator, and the robot (arm driver, contact check).

# ---- the camera (renderer of common/sim_world + noise) and the scene generator: frontel_sim_camera (no bus) ----
find_path(FRONTEL_BULLET_INCLUDE_DIR btBulletDynamicsCommon.h PATH_SUFFIXES bullet REQUIRED)
foreach(lib BulletDynamics BulletCollision LinearMath)
  find_library(FRONTEL_${lib}_LIBRARY ${lib} REQUIRED)
endforeach()
set(FRONTEL_SIM_CAMERA_SOURCES src/depth_noise.cc src/gaussian.cc src/scene_generator.cc)
if(FRONTEL_WITH_GL)
  list(APPEND FRONTEL_SIM_CAMERA_SOURCES src/depth_camera.cc)
endif()
add_library(frontel_sim_camera ${FRONTEL_SIM_CAMERA_SOURCES})
frontel_target_defaults(frontel_sim_camera)
target_include_directories(frontel_sim_camera PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_include_directories(frontel_sim_camera SYSTEM PRIVATE "${FRONTEL_BULLET_INCLUDE_DIR}")
target_link_libraries(frontel_sim_camera PUBLIC frontel::sim_world
  PRIVATE ${FRONTEL_BulletDynamics_LIBRARY} ${FRONTEL_BulletCollision_LIBRARY} ${FRONTEL_LinearMath_LIBRARY})
frontel_algorithm_library(frontel_sim_camera)

add_executable(frontel-scene-gen scene_gen_main.cc)
frontel_target_defaults(frontel-scene-gen)
target_link_libraries(frontel-scene-gen PRIVATE frontel_sim_camera)

# ---- the arm: trajectory validation and following, its state file, ground-truth contact check ----
add_library(frontel_sim_arm src/arm_driver.cc src/arm_state.cc src/contact_checker.cc)
frontel_target_defaults(frontel_sim_arm)
target_include_directories(frontel_sim_arm PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_include_directories(frontel_sim_arm SYSTEM PRIVATE "${FRONTEL_BULLET_INCLUDE_DIR}")
target_link_libraries(frontel_sim_arm PUBLIC frontel::robot frontel::sim_world
  PRIVATE ${FRONTEL_BulletCollision_LIBRARY} ${FRONTEL_LinearMath_LIBRARY})
frontel_algorithm_library(frontel_sim_arm)

# ---- frontel-sim: the service (arm + camera on the bus) ----
if(FRONTEL_WITH_GL)
  add_library(frontel_sim_service service/sim_service.cc)
  frontel_target_defaults(frontel_sim_service)
  target_include_directories(frontel_sim_service PUBLIC "${PROJECT_SOURCE_DIR}")
  target_link_libraries(frontel_sim_service PUBLIC frontel_sim_arm frontel_sim_camera frontel::bus)
  add_executable(frontel-sim main.cc)
  frontel_target_defaults(frontel-sim)
  target_link_libraries(frontel-sim PRIVATE frontel_sim_service)
endif()
