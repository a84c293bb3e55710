frontel_add_test(sensor_test SOURCES sensor_test.cc LIBS frontel_sensor_service opencv_imgcodecs LABELS unit)
frontel_add_test(dataset_test SOURCES dataset_test.cc LIBS frontel_sensor_service opencv_imgcodecs LABELS unit TIMEOUT 180)
