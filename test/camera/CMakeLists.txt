# frontel-camera: the Kinect model and the fakenect folder (common/core),
# the clock estimator, the service with a scripted device, the libfreenect
# driver against Debian's fakenect, and the OpenNI2 driver without a device.
frontel_add_test(kinect_depth_test SOURCES kinect_depth_test.cc LIBS frontel::common LABELS unit TIMEOUT 30)
frontel_add_test(fakenect_folder_test SOURCES fakenect_folder_test.cc LIBS frontel::common LABELS unit TIMEOUT 30)
frontel_add_test(clock_sync_test SOURCES clock_sync_test.cc LIBS frontel::camera LABELS unit TIMEOUT 30)
frontel_add_test(camera_service_test SOURCES camera_service_test.cc LIBS frontel::camera_service LABELS unit TIMEOUT 30)

# fakenect's libfreenect (Debian libfreenect0.5 ships it beside the real one)
# replaces the real library through LD_LIBRARY_PATH, as Debian's fakenect
# wrapper does.
find_library(FRONTEL_FAKENECT_LIBRARY freenect
             PATHS "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/fakenect" NO_DEFAULT_PATH REQUIRED)
get_filename_component(FRONTEL_FAKENECT_DIR "${FRONTEL_FAKENECT_LIBRARY}" DIRECTORY)
frontel_add_test(freenect_fakenect_test SOURCES freenect_fakenect_test.cc LIBS frontel::camera LABELS unit TIMEOUT 30)
set_property(TEST freenect_fakenect_test APPEND PROPERTY ENVIRONMENT "LD_LIBRARY_PATH=${FRONTEL_FAKENECT_DIR}")

if(FRONTEL_OPENNI2_INCLUDE_DIR AND FRONTEL_OPENNI2_LIBRARY)  # as services/camera decides
  frontel_add_test(openni2_test SOURCES openni2_test.cc LIBS frontel::camera LABELS unit TIMEOUT 30)
  target_include_directories(openni2_test SYSTEM PRIVATE "${FRONTEL_OPENNI2_INCLUDE_DIR}")
endif()

# frontel-camera on fakenect against frontel-sim's own camera, through
# frontel-sensor and frontel-tsdf (processes in the private namespace).
if(FRONTEL_WITH_GL)
  frontel_add_test(camera_fakenect_bus_test SOURCES camera_fakenect_bus_test.cc
                   LIBS frontel::bus yaml-cpp opencv_core LABELS bus gl slow TIMEOUT 180)
  target_compile_definitions(camera_fakenect_bus_test PRIVATE FRONTEL_FAKENECT_DIR="${FRONTEL_FAKENECT_DIR}")
  add_dependencies(camera_fakenect_bus_test frontel-sim frontel-sensor frontel-tsdf frontel-camera)
endif()
