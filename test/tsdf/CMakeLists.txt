# frontel-tsdf tests: analytic scenes (unit) and the comparison with Open3D's
# UniformTSDFVolume on the ICL-NUIM living room frames.
frontel_add_test(tsdf_volume_test SOURCES tsdf_volume_test.cc LIBS frontel::tsdf LABELS unit TIMEOUT 60)
# The fused living room against Open3D's UniformTSDFVolume (same frames and
# parameters): surfaces agree within a voxel. 256³ and 8 frames: ~10 s on the
# shared 2-core VM, hence slow.
find_package(Open3D CONFIG REQUIRED)
frontel_add_test(tsdf_open3d_test SOURCES tsdf_open3d_test.cc LIBS frontel::tsdf Open3D::Open3D opencv_imgcodecs
                 LABELS slow TIMEOUT 120)
frontel_add_test(tsdf_fusion_test SOURCES fusion_test.cc LIBS frontel::tsdf LABELS unit TIMEOUT 60)
frontel_add_test(tsdf_params_test SOURCES tsdf_params_test.cc LIBS frontel::tsdf LABELS unit TIMEOUT 60)
frontel_add_test(tsdf_octree_test SOURCES empty_octree_test.cc LIBS frontel::tsdf LABELS unit TIMEOUT 60)
frontel_add_test(tsdf_point_cloud_test SOURCES point_cloud_test.cc LIBS frontel::tsdf LABELS unit TIMEOUT 60)
frontel_add_test(tsdf_fuse_cli_test SOURCES fuse_cli_test.cc LIBS frontel::map_model frontel::bus LABELS unit TIMEOUT 60)
add_dependencies(tsdf_fuse_cli_test frontel-tsdf)
# Offline fusion of LCM logs (FuseLog): posed and raw frames, bad events, the log's clock.
frontel_add_test(tsdf_log_fusion_test SOURCES log_fusion_test.cc LIBS frontel_tsdf_log LABELS unit TIMEOUT 60)
# Checkpoints: bit-exact round trips, incremental = full, refused corrupt files.
find_package(zstd CONFIG REQUIRED)  # the test writes a hostile checkpoint body itself
frontel_add_test(tsdf_checkpoint_test SOURCES checkpoint_test.cc LIBS frontel::tsdf zstd::libzstd_shared LABELS unit TIMEOUT 60)
frontel_add_test(tsdf_ray_cast_test SOURCES ray_cast_test.cc LIBS frontel::tsdf LABELS unit TIMEOUT 60)
# TsdfService on memq:// with a 64³ volume: POI_INIT, OBSERVE, acks, deltas,
# collision map, bad and stale frames, RCP scoring.
frontel_add_test(tsdf_service_test SOURCES tsdf_service_test.cc LIBS frontel::tsdf_service LABELS unit TIMEOUT 60)
# frontel-map + frontel-tsdf processes in the private namespace: POI_INIT and
# OBSERVE deltas applied by the map (MAP_STATUS lists their ids).
frontel_add_test(tsdf_bus_test SOURCES tsdf_bus_test.cc LIBS frontel::bus opencv_core LABELS bus TIMEOUT 60)
add_dependencies(tsdf_bus_test frontel-tsdf frontel-map)
# kill -9 of frontel-tsdf between two OBSERVEs (processes in the namespace):
# the respawn restores its checkpoint, unknown-voxel counts unchanged.
frontel_add_test(tsdf_checkpoint_bus_test SOURCES tsdf_checkpoint_bus_test.cc
                 LIBS frontel::bus opencv_core LABELS bus TIMEOUT 90)
add_dependencies(tsdf_checkpoint_bus_test frontel-tsdf frontel-map)
# ParallelFor and its persistent worker pool (services/tsdf/src/parallel.h, private).
frontel_add_test(tsdf_parallel_test SOURCES parallel_test.cc LIBS frontel::tsdf LABELS unit TIMEOUT 60)
target_include_directories(tsdf_parallel_test PRIVATE "${PROJECT_SOURCE_DIR}/services/tsdf/src")
frontel_add_test(tsdf_voxel_order_sort_test SOURCES voxel_order_sort_test.cc LIBS frontel::tsdf LABELS unit TIMEOUT 60)
target_include_directories(tsdf_voxel_order_sort_test PRIVATE "${PROJECT_SOURCE_DIR}/services/tsdf/src")
