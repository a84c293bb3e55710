# Multi-process tests on udpm://, each run inside `frontel isolated`.
frontel_add_test(bus_multiprocess_test SOURCES bus_multiprocess_test.cc LABELS bus TIMEOUT 120)
add_dependencies(bus_multiprocess_test frontel-bustool)
# The guard itself: the same binary run directly on the host network must
# refuse, with the reason, before it touches the bus.
add_test(NAME bus_test_refuses_host_network COMMAND bus_multiprocess_test)
set_tests_properties(bus_test_refuses_host_network PROPERTIES
  LABELS unit WILL_FAIL FALSE
  PASS_REGULAR_EXPRESSION "bus test refused to run: .*interfaces other than loopback|bus test refused to run: FRONTEL_ISOLATED is not set")

# `frontel spy` under Xvfb in the namespace (needs a JDK, lcm.jar, Xvfb).
if(Java_JAVA_EXECUTABLE AND LCM_JAR)
  add_test(NAME spy_headless_test
           COMMAND ${PROJECT_SOURCE_DIR}/scripts/isolated.sh ${CMAKE_CURRENT_SOURCE_DIR}/spy_headless_test.sh
                   ${CMAKE_CURRENT_BINARY_DIR}/spy)
  set_tests_properties(spy_headless_test PROPERTIES LABELS "bus" TIMEOUT 150
    ENVIRONMENT "FRONTEL_SOURCE_DIR=${PROJECT_SOURCE_DIR};FRONTEL_BINARY_DIR=${PROJECT_BINARY_DIR}")
endif()

if(FRONTEL_WITH_GL)
  frontel_add_test(sim_sensor_test SOURCES sim_sensor_test.cc LIBS frontel::robot yaml-cpp LABELS bus gl TIMEOUT 180)
  add_dependencies(sim_sensor_test frontel-sim frontel-sensor frontel-sheriff)
  # A recorded run replayed through config/procman/replay.cfg and fused
  # offline by `frontel-tsdf fuse LOG` gives the live map back (issue 22).
  frontel_add_test(replay_bus_test SOURCES replay_bus_test.cc LIBS frontel::robot frontel_map yaml-cpp
                   LABELS bus gl TIMEOUT 240)
  add_dependencies(replay_bus_test frontel-sim frontel-sensor frontel-tsdf frontel-map frontel-sheriff
                   frontel-bustool)
endif()

# frontel-bustool arm-check: frontel-sim passes, a driver that never moves fails.
frontel_add_test(arm_check_bus_test SOURCES arm_check_bus_test.cc LIBS frontel::robot LABELS bus slow TIMEOUT 180)
add_dependencies(arm_check_bus_test frontel-bustool frontel-sim)
