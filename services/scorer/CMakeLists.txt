# frontel-scorer: renders candidate views against Σ/Φ and scores them (SRP).
add_library(frontel_scorer cpu_splatter.cc)
frontel_target_defaults(frontel_scorer)
target_include_directories(frontel_scorer PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(frontel_scorer PUBLIC frontel::common PRIVATE Threads::Threads)
