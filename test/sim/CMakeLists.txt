frontel_add_test(arm_driver_test SOURCES arm_driver_test.cc LIBS frontel_sim_arm LABELS unit)
