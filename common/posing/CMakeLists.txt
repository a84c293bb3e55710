# libfrontel_posing (frontel::posing, no LCM): depth frames posed from the
# arm's joint states (the joint-state buffer, forward kinematics + hand-eye
# at the exposure, the depth filters). frontel-sensor runs it live;
# `frontel-tsdf fuse RUN.lcmlog` runs the same code on a recording's raw
# frames, so an offline fusion poses exactly as the live sensor does.
add_library(frontel_posing src/joint_state_buffer.cc src/base_state_buffer.cc src/frame_poser.cc)
add_library(frontel::posing ALIAS frontel_posing)
frontel_target_defaults(frontel_posing)
target_include_directories(frontel_posing PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(frontel_posing PUBLIC frontel::common frontel::robot opencv_core PRIVATE opencv_imgproc)
frontel_algorithm_library(frontel_posing)
