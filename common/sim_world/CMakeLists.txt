# libfrontel_sim_world: the simulated world (no LCM bus): scene files and
# their meshes (config/scenes/*.yaml, assimp), procedural meshes, surface
# sampling for the ground truth and, with GL, the exact depth image of the
# true scene (EGL). The simulator renders its camera and checks contacts
# with it; the evaluation takes its ground truth from it.
find_package(assimp REQUIRED)
set(FRONTEL_SIM_WORLD_SOURCES src/ground_truth.cc src/mesh_tools.cc src/procedural_meshes.cc src/scene_loader.cc)
if(FRONTEL_WITH_GL)
  list(APPEND FRONTEL_SIM_WORLD_SOURCES src/depth_renderer.cc)
endif()
add_library(frontel_sim_world ${FRONTEL_SIM_WORLD_SOURCES})
add_library(frontel::sim_world ALIAS frontel_sim_world)
frontel_target_defaults(frontel_sim_world)
target_include_directories(frontel_sim_world PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(frontel_sim_world PUBLIC frontel::common Eigen3::Eigen opencv_core yaml-cpp
  PRIVATE assimp::assimp)
frontel_algorithm_library(frontel_sim_world)
if(FRONTEL_WITH_GL)
  target_link_libraries(frontel_sim_world PRIVATE frontel::gl)
  target_compile_definitions(frontel_sim_world PUBLIC FRONTEL_SIM_WITH_GL=1)
endif()
