add_executable(frontel-bustool main.cc play.cc record.cc replay_check.cc)
frontel_target_defaults(frontel-bustool)
target_link_libraries(frontel-bustool PRIVATE frontel::bus procman_lcmtypes)
target_include_directories(frontel-bustool PRIVATE "${PROJECT_SOURCE_DIR}")
