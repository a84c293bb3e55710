# frontel-camera: a real depth camera on DEPTH_RAW.
#   frontel_camera: the device abstraction, the clock estimator, the
#     libfreenect driver (Kinect v1; also runs against Debian's fakenect) and,
#     when libopenni2-dev is installed, the OpenNI2 driver. No LCM.
#   frontel_camera_service + frontel-camera: the bus adapter.
find_path(FRONTEL_FREENECT_INCLUDE_DIR libfreenect.h REQUIRED)
find_library(FRONTEL_FREENECT_LIBRARY freenect REQUIRED)
find_path(FRONTEL_OPENNI2_INCLUDE_DIR OpenNI.h PATH_SUFFIXES openni2)
find_library(FRONTEL_OPENNI2_LIBRARY OpenNI2)

set(FRONTEL_CAMERA_SOURCES src/camera_params.cc src/clock_sync.cc src/freenect_device.cc)
if(FRONTEL_OPENNI2_INCLUDE_DIR AND FRONTEL_OPENNI2_LIBRARY)
  set(FRONTEL_CAMERA_WITH_OPENNI2 ON)
  list(APPEND FRONTEL_CAMERA_SOURCES src/openni2_device.cc)
  message(STATUS "frontel-camera: OpenNI2 driver with ${FRONTEL_OPENNI2_LIBRARY}")
else()
  set(FRONTEL_CAMERA_WITH_OPENNI2 OFF)
  message(STATUS "frontel-camera: no OpenNI2 (libopenni2-dev): built without its driver")
endif()

add_library(frontel_camera ${FRONTEL_CAMERA_SOURCES})
frontel_target_defaults(frontel_camera)
target_include_directories(frontel_camera PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_include_directories(frontel_camera SYSTEM PRIVATE "${FRONTEL_FREENECT_INCLUDE_DIR}")
target_link_libraries(frontel_camera PUBLIC frontel::common PRIVATE "${FRONTEL_FREENECT_LIBRARY}" ${CMAKE_DL_LIBS})
if(FRONTEL_CAMERA_WITH_OPENNI2)
  target_compile_definitions(frontel_camera PUBLIC FRONTEL_CAMERA_WITH_OPENNI2)
  target_include_directories(frontel_camera SYSTEM PRIVATE "${FRONTEL_OPENNI2_INCLUDE_DIR}")
  target_link_libraries(frontel_camera PRIVATE "${FRONTEL_OPENNI2_LIBRARY}")
endif()
add_library(frontel::camera ALIAS frontel_camera)
frontel_algorithm_library(frontel_camera)

add_library(frontel_camera_service service/camera_service.cc)
frontel_target_defaults(frontel_camera_service)
target_include_directories(frontel_camera_service PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(frontel_camera_service PUBLIC frontel_camera frontel::bus)
add_library(frontel::camera_service ALIAS frontel_camera_service)

add_executable(frontel-camera main.cc)
frontel_target_defaults(frontel-camera)
target_link_libraries(frontel-camera PRIVATE frontel_camera_service)
