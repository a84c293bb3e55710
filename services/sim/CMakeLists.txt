# frontel-sim: the simulated world (scenes, meshes, scene generator, depth
# camera, noise) and the robot (arm driver, URDF kinematics).

# ---- simulated world and depth camera: frontel_sim_world (no LCM bus) ----
find_package(assimp REQUIRED)
find_path(FRONTEL_BULLET_INCLUDE_DIR btBulletDynamicsCommon.h PATH_SUFFIXES bullet REQUIRED)
foreach(lib BulletDynamics BulletCollision LinearMath)
  find_library(FRONTEL_${lib}_LIBRARY ${lib} REQUIRED)
endforeach()

set(FRONTEL_SIM_WORLD_SOURCES
  depth_noise.cc
  ground_truth.cc
  mesh_tools.cc
  procedural_meshes.cc
  scene_generator.cc
  scene_loader.cc)
if(FRONTEL_WITH_GL)
  find_package(OpenGL REQUIRED COMPONENTS EGL OpenGL)
  list(APPEND FRONTEL_SIM_WORLD_SOURCES depth_camera.cc depth_renderer.cc)
endif()
add_library(frontel_sim_world ${FRONTEL_SIM_WORLD_SOURCES})
add_library(frontel::sim_world ALIAS frontel_sim_world)
frontel_target_defaults(frontel_sim_world)
target_include_directories(frontel_sim_world PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}")
target_include_directories(frontel_sim_world SYSTEM PRIVATE "${FRONTEL_BULLET_INCLUDE_DIR}")
target_link_libraries(frontel_sim_world
  PUBLIC frontel::common Eigen3::Eigen opencv_core yaml-cpp
  PRIVATE assimp::assimp ${FRONTEL_BulletDynamics_LIBRARY} ${FRONTEL_BulletCollision_LIBRARY}
          ${FRONTEL_LinearMath_LIBRARY})
if(FRONTEL_WITH_GL)
  target_link_libraries(frontel_sim_world PRIVATE frontel::gl)
  target_compile_definitions(frontel_sim_world PUBLIC FRONTEL_SIM_WITH_GL=1)
endif()

add_executable(frontel-scene-gen scene_gen_main.cc)
frontel_target_defaults(frontel-scene-gen)
target_link_libraries(frontel-scene-gen PRIVATE frontel_sim_world)
# ---- end of simulated world and depth camera ----

# ---- the arm: trajectory validation and following, ground-truth contact check ----
add_library(frontel_sim_arm arm_driver.cc contact_checker.cc)
frontel_target_defaults(frontel_sim_arm)
target_include_directories(frontel_sim_arm PUBLIC "${PROJECT_SOURCE_DIR}")
target_include_directories(frontel_sim_arm SYSTEM PRIVATE "${FRONTEL_BULLET_INCLUDE_DIR}")
target_link_libraries(frontel_sim_arm PUBLIC frontel::robot
  PRIVATE ${FRONTEL_BulletCollision_LIBRARY} ${FRONTEL_LinearMath_LIBRARY})

# ---- frontel-sim: the service (arm + camera on the bus) ----
if(FRONTEL_WITH_GL)
  add_library(frontel_sim_service sim_service.cc)
  frontel_target_defaults(frontel_sim_service)
  target_link_libraries(frontel_sim_service PUBLIC frontel_sim_arm frontel_sim_world)
  add_executable(frontel-sim main.cc)
  frontel_target_defaults(frontel-sim)
  target_link_libraries(frontel-sim PRIVATE frontel_sim_service)
endif()
