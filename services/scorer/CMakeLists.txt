# frontel-scorer: renders candidate views against Σ/Φ and scores them (SRP).
#   frontel_scorer          the cpu splatter (no bus)
#   frontel_scorer_service  ScorerService: the replica and SCORE_REQUEST on the bus
add_library(frontel_scorer cpu_splatter.cc)
frontel_target_defaults(frontel_scorer)
target_include_directories(frontel_scorer PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(frontel_scorer PUBLIC frontel::common PRIVATE Threads::Threads)

add_library(frontel_scorer_service scorer_service.cc)
frontel_target_defaults(frontel_scorer_service)
target_link_libraries(frontel_scorer_service PUBLIC frontel_scorer frontel::map_sync frontel::common)

add_executable(frontel-scorer main.cc)
frontel_target_defaults(frontel-scorer)
target_link_libraries(frontel-scorer PRIVATE frontel_scorer_service)
