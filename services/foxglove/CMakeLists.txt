# frontel-foxglove: the Foxglove WebSocket bridge, MCAP export, the built-in view.
#   frontel_foxglove          the algorithm: WebSocket codec and server, MCAP writer,
#                             Foxglove schemas and scene presentation (no LCM)
#   frontel_foxglove_service  the bus adapter: LCM messages -> Foxglove messages
#   frontel-foxglove          the live bridge; frontel-mcap the log exporter
find_package(nlohmann_json REQUIRED)
find_package(OpenSSL REQUIRED)
add_library(frontel_foxglove src/websocket.cc src/ws_server.cc src/mcap_writer.cc src/schemas.cc src/scene.cc src/forwarder.cc
                             src/sink.cc)
frontel_target_defaults(frontel_foxglove)
target_include_directories(frontel_foxglove PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(frontel_foxglove PUBLIC frontel::common Eigen3::Eigen nlohmann_json::nlohmann_json
                                       PRIVATE OpenSSL::Crypto)
frontel_algorithm_library(frontel_foxglove)

add_library(frontel_foxglove_service service/bridge.cc service/lcm_json.cc)
frontel_target_defaults(frontel_foxglove_service)
target_include_directories(frontel_foxglove_service PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(frontel_foxglove_service PUBLIC frontel_foxglove frontel::bus frontel::map_sync frontel::robot
                                               procman_lcmtypes)

add_executable(frontel-foxglove main.cc)
frontel_target_defaults(frontel-foxglove)
target_link_libraries(frontel-foxglove PRIVATE frontel_foxglove_service)

add_executable(frontel-mcap mcap_main.cc)
frontel_target_defaults(frontel-mcap)
target_link_libraries(frontel-mcap PRIVATE frontel_foxglove_service frontel::sim_world)
