# frontel-sensor: poses depth frames from joint states (FK + hand-eye), plays datasets.
#   frontel_sensor          include/ + src/: joint-state buffer, frame poser and filters (no bus)
#   frontel_sensor_service  service/: DEPTH_RAW + JOINT_STATE in, DEPTH_FRAME out; the dataset player
#   frontel-sensor          main.cc
add_library(frontel_sensor src/joint_state_buffer.cc src/frame_poser.cc)
frontel_target_defaults(frontel_sensor)
target_include_directories(frontel_sensor PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(frontel_sensor PUBLIC frontel::common frontel::robot opencv_core PRIVATE opencv_imgproc)
frontel_algorithm_library(frontel_sensor)

add_library(frontel_sensor_service service/sensor_service.cc)
frontel_target_defaults(frontel_sensor_service)
target_include_directories(frontel_sensor_service PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(frontel_sensor_service PUBLIC frontel_sensor frontel::bus)

add_executable(frontel-sensor main.cc)
frontel_target_defaults(frontel-sensor)
target_link_libraries(frontel-sensor PRIVATE frontel_sensor_service)
