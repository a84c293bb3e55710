# frontel-sensor: poses depth frames from joint states (FK + hand-eye), plays datasets.
add_library(frontel_sensor joint_state_buffer.cc frame_poser.cc dataset.cc sensor_service.cc)
frontel_target_defaults(frontel_sensor)
target_include_directories(frontel_sensor PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(frontel_sensor PUBLIC frontel::common frontel::robot PRIVATE opencv_imgproc opencv_imgcodecs)

add_executable(frontel-sensor main.cc)
frontel_target_defaults(frontel-sensor)
target_link_libraries(frontel-sensor PRIVATE frontel_sensor)
