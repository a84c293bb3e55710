# frontel-sensor: poses depth frames from joint states (FK + hand-eye), plays datasets.
#   (the posing itself, joint-state buffer, frame poser and filters, is common's
#   frontel::posing: `frontel-tsdf fuse` poses a recording's raw frames with it too)
#   frontel_sensor_service  service/: DEPTH_RAW + JOINT_STATE in, DEPTH_FRAME out; the dataset player
#   frontel-sensor          main.cc
add_library(frontel_sensor_service service/sensor_service.cc)
frontel_target_defaults(frontel_sensor_service)
target_include_directories(frontel_sensor_service PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(frontel_sensor_service PUBLIC frontel::posing frontel::bus)

add_executable(frontel-sensor main.cc)
frontel_target_defaults(frontel-sensor)
target_link_libraries(frontel-sensor PRIVATE frontel_sensor_service)
