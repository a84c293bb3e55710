frontel_add_test(robot_model_test SOURCES robot_model_test.cc LIBS frontel::robot LABELS unit)
