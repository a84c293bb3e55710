# Benchmarks: ./frontel bench NAME --out FILE runs bin/bench_NAME and writes
# Google Benchmark JSON to FILE.
add_executable(bench_common bench_common.cc)
frontel_target_defaults(bench_common)
target_link_libraries(bench_common PRIVATE frontel::bus frontel_test_paths benchmark::benchmark opencv_imgcodecs)

# bench_tsdf: frontel's TSDF fusion against Open3D's VoxelBlockGrid,
# ScalableTSDFVolume and UniformTSDFVolume; writes its own JSON (keys in
# bench_tsdf.cc) to the --benchmark_out file. OpenMP and TBB: to hold Open3D's
# CPU kernels to the bench's thread count.
# The simulated scan of scenario 1 (EGL depth camera) that bench_scorer maps
# and bench_tsdf fuses (sim_scan.h).
if(FRONTEL_WITH_GL)
  add_library(frontel_bench_sim_scan STATIC sim_scan.cc)
  frontel_target_defaults(frontel_bench_sim_scan)
  target_link_libraries(frontel_bench_sim_scan PUBLIC frontel_sim_world frontel::common opencv_core)
  set_target_properties(frontel_bench_sim_scan PROPERTIES EXCLUDE_FROM_ALL TRUE)
endif()

find_package(Open3D CONFIG REQUIRED)
find_package(OpenMP REQUIRED)
find_package(TBB CONFIG REQUIRED)
add_executable(bench_tsdf bench_tsdf.cc)
frontel_target_defaults(bench_tsdf)
target_link_libraries(bench_tsdf PRIVATE frontel::tsdf frontel_scorer frontel::common frontel_test_paths Open3D::Open3D
                      opencv_imgcodecs OpenMP::OpenMP_CXX TBB::tbb)
if(FRONTEL_WITH_GL)  # the 0.5-1.5 m record fuses the simulated scan of scenario 1
  target_link_libraries(bench_tsdf PRIVATE frontel_bench_sim_scan)
endif()

# bench_checkpoint: frontel-tsdf's checkpoint (full, incremental, restore) at
# 512³ on the living room; writes its own JSON (keys in bench_checkpoint.cc).
add_executable(bench_checkpoint bench_checkpoint.cc)
frontel_target_defaults(bench_checkpoint)
target_include_directories(bench_checkpoint PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_checkpoint PRIVATE frontel::tsdf frontel::common frontel_test_paths)

# bench_shift: KinFu LS shifts by E/3 on a recorded frontel-tsdf state (a
# demo's checkpoint folder, --state DIR); writes its own JSON (bench_shift.cc).
add_executable(bench_shift bench_shift.cc)
frontel_target_defaults(bench_shift)
target_link_libraries(bench_shift PRIVATE frontel::tsdf frontel::common)

# bench_sim: the simulated depth camera (EGL) on scenario 1, frames/s with
# and without the noise model.
if(FRONTEL_WITH_GL)
  add_executable(bench_sim bench_sim.cc)
  frontel_target_defaults(bench_sim)
  target_link_libraries(bench_sim PRIVATE frontel_sim_camera benchmark::benchmark)
endif()

# bench_map: frontel-map's store, layouts and a 1 M-element sync over udpm://;
# a plain program that re-executes itself inside scripts/isolated.sh and
# writes its own JSON (keys in bench_map.cc) to the --benchmark_out file.
add_executable(bench_map bench_map.cc)
frontel_target_defaults(bench_map)
target_include_directories(bench_map PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_map PRIVATE frontel::map_sync)

# bench_scorer: SRP (cpu splatter, per roll and roll sharing) against RCP/RCV
# and an OctoMap unknown-cell count, 960 views at 560x540 on scenario 1 fused
# by frontel-tsdf; a plain program writing its own JSON (keys in bench_scorer.cc).
add_executable(bench_scorer bench_scorer.cc)
frontel_target_defaults(bench_scorer)
target_include_directories(bench_scorer PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_scorer PRIVATE frontel_scorer frontel::tsdf)
if(FRONTEL_WITH_GL)  # the map is simulated with the EGL depth camera; SRP gl beside the cpu
  target_link_libraries(bench_scorer PRIVATE frontel_bench_sim_scan frontel_scorer_gl)
  target_compile_definitions(bench_scorer PRIVATE FRONTEL_BENCH_SCORER_GL=1)
endif()

# Benchmarks are built on demand (./frontel bench NAME builds bench_NAME), so
# `./frontel test` and CI do not pay for them.
foreach(bench bench_common bench_tsdf bench_checkpoint bench_shift bench_sim bench_map bench_scorer)
  if(TARGET ${bench})
    set_target_properties(${bench} PROPERTIES EXCLUDE_FROM_ALL TRUE)
  endif()
endforeach()

# bench_scale: how the map server, snapshots, a replica's sync (also lossy)
# and SRP grow with maps of 1, 3 and 10 M elements, and SCORE_REQUESTs of
# several POIs over shards (issue 20); writes its own JSON (keys in bench_scale.cc).
add_executable(bench_scale bench_scale.cc)
frontel_target_defaults(bench_scale)
target_include_directories(bench_scale PRIVATE "${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_scale PRIVATE frontel::map_sync frontel_scorer)
add_test(NAME bench_scale_smoke
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/isolated.sh bash ${CMAKE_CURRENT_SOURCE_DIR}/bench_scale_smoke.sh
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
set_tests_properties(bench_scale_smoke PROPERTIES LABELS "bus;slow" TIMEOUT 240
                     ENVIRONMENT "FRONTEL_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
