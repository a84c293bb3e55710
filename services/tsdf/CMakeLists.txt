# frontel-tsdf: libfrontel_tsdf (TSDF volume with unknown space, projective
# integration, KinFu LS shifting with the point cloud and the octree Ω,
# surfel/frontel extraction, POI clearing, the OctoMap collision map, RCV/RCP
# ray casting, PLY output; Σ/Φ held in common's map::ElementMap; no LCM),
# frontel_tsdf_service (TsdfService: the
# library on the bus; extractions as map deltas) and the thin frontel-tsdf
# main (its offline `fuse` reads datasets with common's reader).
# Checkpoints of the state (checkpoint.h) are zstd-compressed.
find_package(octomap REQUIRED)
find_package(zstd CONFIG REQUIRED)
add_library(frontel_tsdf
  src/checkpoint.cc
  src/collision_map.cc
  src/ply.cc
  src/empty_octree.cc
  src/extraction.cc
  src/fusion.cc
  src/point_cloud.cc
  src/integrate_kernels.cc
  src/map_delta.cc
  src/parallel.cc
  src/ray_cast.cc
  src/tsdf_volume.cc
  src/voxel_order_sort.cc)
add_library(frontel::tsdf ALIAS frontel_tsdf)
# The plain and the AVX2 voxel updates must give the same bits: no
# contraction into FMA even where a build enables it (-march=native).
set_source_files_properties(src/integrate_kernels.cc PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
frontel_target_defaults(frontel_tsdf)
target_include_directories(frontel_tsdf PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_include_directories(frontel_tsdf SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(frontel_tsdf PUBLIC frontel::common frontel::map_model Eigen3::Eigen opencv_core ${OCTOMAP_LIBRARIES}
                      PRIVATE Threads::Threads zstd::libzstd_shared)
frontel_algorithm_library(frontel_tsdf)

add_library(frontel_tsdf_service service/tsdf_service.cc service/tsdf_checkpoint.cc)
add_library(frontel::tsdf_service ALIAS frontel_tsdf_service)
frontel_target_defaults(frontel_tsdf_service)
target_include_directories(frontel_tsdf_service PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(frontel_tsdf_service PUBLIC frontel::tsdf frontel::map_model frontel::bus)

# `frontel-tsdf fuse RUN.lcmlog`: the service on memq:// fed from an LCM log,
# raw frames posed with frontel-sensor's core library (not its bus service).
add_library(frontel_tsdf_log service/log_fusion.cc)
frontel_target_defaults(frontel_tsdf_log)
target_link_libraries(frontel_tsdf_log PUBLIC frontel::tsdf_service frontel::posing frontel::robot)

add_executable(frontel-tsdf src/main.cc)
frontel_target_defaults(frontel-tsdf)
target_link_libraries(frontel-tsdf PRIVATE frontel::tsdf_service frontel_tsdf_log)
