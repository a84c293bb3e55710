# common/core (libfrontel_common, frontel::common): no LCM. Geometry, camera,
#   view sampling, config, joint states and trajectories, the volume grid the
#   tsdf and its predictors share, depth PNGs, logging, clocks, processes.
# common/bus (libfrontel_bus, frontel::bus): the LCM side. The guarded
#   pub/sub with bounded decoding, heartbeat, request/retry, chunking, the
#   depth image and map message codecs and the conversions between message
#   structs and common's types.
# Algorithm libraries link frontel::common only; the build refuses one that
# reaches LCM (frontel_check_algorithm_libraries, cmake/FrontelArchitecture.cmake).
add_library(frontel_common
  core/src/camera.cc
  core/src/cli.cc
  core/src/config.cc
  core/src/dataset.cc
  core/src/depth_png.cc
  core/src/durable_file.cc
  core/src/fakenect_folder.cc
  core/src/geometry.cc
  core/src/kinect_depth.cc
  core/src/log.cc
  core/src/machine.cc
  core/src/process.cc
  core/src/request_id.cc
  core/src/resources.cc
  core/src/system_config.cc
  core/src/time.cc
  core/src/view_sampling.cc
  core/src/volume_grid.cc)
add_library(frontel::common ALIAS frontel_common)
frontel_target_defaults(frontel_common)
target_include_directories(frontel_common PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/core/include")
target_link_libraries(frontel_common
  PUBLIC Eigen3::Eigen yaml-cpp opencv_core
  PRIVATE opencv_imgcodecs Threads::Threads)
frontel_algorithm_library(frontel_common)

# common/map_model (libfrontel_map_model, frontel::map_model, headers
#   frontel/map_model/; no LCM): the surfel map everyone shares: elements and
#   their byte layouts, blocks, clear regions, deltas, the store that applies
#   them, the producer's element map with its change tracker, snapshots and
#   PLY. frontel-map serves it, frontel-tsdf holds its Σ/Φ in it and emits
#   deltas of it, replicas hold it; its wire forms are common/bus's map_codec.h.
add_library(frontel_map_model
  map_model/src/element_codec.cc
  map_model/src/change_tracker.cc
  map_model/src/element_map.cc
  map_model/src/map_store.cc
  map_model/src/ply.cc
  map_model/src/snapshot.cc)
add_library(frontel::map_model ALIAS frontel_map_model)
frontel_target_defaults(frontel_map_model)
target_include_directories(frontel_map_model PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/map_model/include")
target_link_libraries(frontel_map_model PUBLIC frontel_common Eigen3::Eigen)
frontel_algorithm_library(frontel_map_model)

add_library(frontel_bus
  bus/src/bus.cc
  bus/src/chunking.cc
  bus/src/depth_image.cc
  bus/src/heartbeat.cc
  bus/src/lcm_conversions.cc
  bus/src/lcm_log.cc
  bus/src/map_codec.cc
  bus/src/request.cc)
add_library(frontel::bus ALIAS frontel_bus)
frontel_target_defaults(frontel_bus)
target_include_directories(frontel_bus PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/bus/include")
target_link_libraries(frontel_bus
  PUBLIC frontel_common frontel_map_model frontel_lcmtypes LCM::lcm
  PRIVATE opencv_imgcodecs Threads::Threads)

add_subdirectory(robot)
add_subdirectory(posing)
add_subdirectory(gl)
add_subdirectory(sim_world)
