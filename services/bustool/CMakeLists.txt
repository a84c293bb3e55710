# frontel-bustool: bus checks (echo, ping, monitor) and arm-check, the
# conformance check of an arm driver (docs/arm-driver.md).
add_executable(frontel-bustool main.cc arm_check.cc)
frontel_target_defaults(frontel-bustool)
target_link_libraries(frontel-bustool PRIVATE frontel::bus frontel::robot procman_lcmtypes)
