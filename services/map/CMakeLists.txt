# frontel-map: the map server and its sync protocol (DESIGN.md §1, §7). The
# map itself (elements, blocks, deltas, the store, snapshots, PLY) is
# common's frontel::map_model; its wire forms common/bus's map_codec.h.
#   frontel_map       the protocol cores in message types: delta assembly,
#                     the delta log beside the snapshots,
#                     MapService (deltas in, MAP_STATUS out), the sync
#                     server and client (what replicas share)
#   frontel_map_sync  their bus nodes: MapServerNode and SyncClientNode (the
#                     scorer links this for its replica)
add_library(frontel_map
  src/delta_assembler.cc
  src/delta_log.cc
  src/map_service.cc
  src/sync_client.cc
  src/sync_server.cc)
add_library(frontel::map ALIAS frontel_map)
frontel_target_defaults(frontel_map)
target_include_directories(frontel_map PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(frontel_map PUBLIC frontel::map_model frontel::bus Eigen3::Eigen)

add_library(frontel_map_sync src/map_node.cc)
add_library(frontel::map_sync ALIAS frontel_map_sync)
frontel_target_defaults(frontel_map_sync)
target_link_libraries(frontel_map_sync PUBLIC frontel::map frontel::bus)

add_executable(frontel-map main.cc)
frontel_target_defaults(frontel-map)
target_link_libraries(frontel-map PRIVATE frontel::map_sync)
