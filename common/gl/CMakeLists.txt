# libfrontel_gl: headless OpenGL 4.5 core through EGL (a hardware device
# first, Mesa surfaceless otherwise), GLSL loading with includes, checked GL
# calls. Every GL pass builds on it: the simulator's depth camera, the
# scorer's gl backend.
if(NOT FRONTEL_WITH_GL)
  return()
endif()
find_package(OpenGL REQUIRED COMPONENTS EGL OpenGL)
add_library(frontel_gl src/gl_context.cc)
add_library(frontel::gl ALIAS frontel_gl)
frontel_target_defaults(frontel_gl)
target_include_directories(frontel_gl PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(frontel_gl PUBLIC OpenGL::EGL OpenGL::OpenGL PRIVATE frontel::common)
frontel_algorithm_library(frontel_gl)
