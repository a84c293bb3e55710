# Fuzz targets (README.md): one harness per input of the system, each built
#   - with FRONTEL_BUILD_FUZZERS (clang, build-fuzz/ by `./frontel bench
#     fuzz`) as the libFuzzer program fuzz_<name>, and
#   - with FRONTEL_BUILD_TESTS as the unit test fuzz_<name>_replay, which
#     runs the target's seeds and committed corpus once (no libFuzzer), so
#     the harnesses compile and run in every CI build.
find_package(octomap REQUIRED)  # the executive's task headers include OctoMap's
find_package(zstd CONFIG REQUIRED)

if(FRONTEL_BUILD_FUZZERS)
  add_custom_target(frontel_fuzzers)
endif()

function(frontel_fuzz_target name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  set(harness fuzz_${name}.cc fuzz_support.cc ${ARG_SOURCES})
  set(targets "")
  if(FRONTEL_BUILD_FUZZERS)
    add_executable(fuzz_${name} ${harness})
    frontel_target_defaults(fuzz_${name})
    target_link_libraries(fuzz_${name} PRIVATE ${ARG_LIBS})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(frontel_fuzzers fuzz_${name})
    list(APPEND targets fuzz_${name})
  endif()
  if(FRONTEL_BUILD_TESTS)
    frontel_add_test(fuzz_${name}_replay SOURCES ${harness} fuzz_replay_test.cc LIBS ${ARG_LIBS}
                     LABELS unit TIMEOUT 120)
    list(APPEND targets fuzz_${name}_replay)
  endif()
  foreach(t IN LISTS targets)
    target_include_directories(${t} PRIVATE "${PROJECT_SOURCE_DIR}/test" "${PROJECT_SOURCE_DIR}")
    target_include_directories(${t} SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
    target_include_directories(${t} PRIVATE "${PROJECT_SOURCE_DIR}/services/executive/include")
    target_compile_definitions(${t} PRIVATE FRONTEL_FUZZ_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                            FRONTEL_FUZZ_TARGET="${name}")
  endforeach()
endfunction()

frontel_fuzz_target(bus_decode LIBS frontel::bus frontel::map frontel_sim_arm procman_lcmtypes)
frontel_fuzz_target(depth_codec LIBS frontel::bus)
frontel_fuzz_target(chunk_assembler LIBS frontel::bus frontel::map)
frontel_fuzz_target(map_snapshot LIBS frontel::map_model frontel::map)
frontel_fuzz_target(tsdf_checkpoint LIBS frontel::tsdf zstd::libzstd_shared)
# The task loader is one file of the executive's task library, compiled in
# here so the target needs no planner, FCL or OMPL.
frontel_fuzz_target(config_loaders SOURCES "${PROJECT_SOURCE_DIR}/services/executive/src/task_spec.cc"
                    LIBS frontel::bus frontel::sim_world frontel::robot)
frontel_fuzz_target(procman LIBS frontel::procman)
