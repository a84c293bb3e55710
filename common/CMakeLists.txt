# libfrontel_common: geometry, camera, view sampling, config, the bus
# (pub/sub guard, heartbeat, request/retry, chunking), depth image codec,
# logging, clocks, and the volume grid both frontel-tsdf and its predictors
# use (volume_grid.h).
add_library(frontel_common
  src/bus.cc
  src/camera.cc
  src/chunking.cc
  src/cli.cc
  src/config.cc
  src/depth_image.cc
  src/durable_file.cc
  src/geometry.cc
  src/heartbeat.cc
  src/lcm_conversions.cc
  src/log.cc
  src/machine.cc
  src/process.cc
  src/request.cc
  src/resources.cc
  src/system_config.cc
  src/time.cc
  src/view_sampling.cc
  src/volume_grid.cc)
add_library(frontel::common ALIAS frontel_common)
frontel_target_defaults(frontel_common)
target_include_directories(frontel_common PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(frontel_common
  PUBLIC frontel_lcmtypes Eigen3::Eigen yaml-cpp opencv_core LCM::lcm
  PRIVATE opencv_imgcodecs Threads::Threads)
add_subdirectory(robot)
add_subdirectory(gl)
add_subdirectory(sim_world)
