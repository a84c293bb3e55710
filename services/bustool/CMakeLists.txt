# frontel-bustool: bus checks (echo, ping, monitor), arm-check (the
# conformance check of an arm driver, docs/arm-driver.md), and the run
# recorder, player and replay check (record, play, replay-check).
add_executable(frontel-bustool main.cc arm_check.cc play.cc record.cc replay_check.cc)
frontel_target_defaults(frontel-bustool)
target_link_libraries(frontel-bustool PRIVATE frontel::bus frontel::robot procman_lcmtypes)
target_include_directories(frontel-bustool PRIVATE "${PROJECT_SOURCE_DIR}")
