add_executable(frontel-bustool main.cc)
frontel_target_defaults(frontel-bustool)
target_link_libraries(frontel-bustool PRIVATE frontel::bus procman_lcmtypes)
