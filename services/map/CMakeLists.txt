# frontel-map: Σ/Φ store, persistence, sync protocol (DESIGN.md §1, §7).
#   frontel_map       the algorithm: store, codecs, deltas, snapshots, PLY,
#                     sync server and client cores (no bus)
#   frontel_map_sync  the bus side: MapServerNode and SyncClientNode (the
#                     scorer links this for its replica)
add_library(frontel_map
  src/delta_assembler.cc
  src/element_codec.cc
  src/map_service.cc
  src/map_store.cc
  src/ply.cc
  src/snapshot.cc
  src/sync_client.cc
  src/sync_server.cc)
add_library(frontel::map ALIAS frontel_map)
frontel_target_defaults(frontel_map)
target_include_directories(frontel_map PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(frontel_map PUBLIC frontel::bus Eigen3::Eigen)
frontel_algorithm_library(frontel_map KNOWN_LCM "its store and sync cores speak map_block_t/map_delta_t (issue 16 item 2)")

add_library(frontel_map_sync src/map_node.cc)
add_library(frontel::map_sync ALIAS frontel_map_sync)
frontel_target_defaults(frontel_map_sync)
target_link_libraries(frontel_map_sync PUBLIC frontel::map frontel::bus)

add_executable(frontel-map main.cc)
frontel_target_defaults(frontel-map)
target_link_libraries(frontel-map PRIVATE frontel::map_sync)
