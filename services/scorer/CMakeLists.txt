# frontel-scorer: renders candidate views against Σ/Φ and scores them (SRP).
#   frontel_scorer          the cpu splatter, o_ij images and map pictures (no bus, no GL)
#   frontel_scorer_gl       the gl backend (EGL + shaders/scorer_*), with FRONTEL_WITH_GL
#   frontel_scorer_service  ScorerService: the replica and SCORE_REQUEST on the bus;
#                           RenderFollower: a task's pictures (report-renders)
add_library(frontel_scorer block_cull.cc cpu_splatter.cc map_render.cc view_image_png.cc)
frontel_target_defaults(frontel_scorer)
target_include_directories(frontel_scorer PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(frontel_scorer PUBLIC frontel::common PRIVATE Threads::Threads opencv_core opencv_imgcodecs)
frontel_algorithm_library(frontel_scorer)

add_library(frontel_scorer_service render_follower.cc scorer_service.cc)
frontel_target_defaults(frontel_scorer_service)
target_link_libraries(frontel_scorer_service PUBLIC frontel_scorer frontel::map_sync frontel::bus)

if(FRONTEL_WITH_GL)
  add_library(frontel_scorer_gl gl_splatter.cc)
  frontel_target_defaults(frontel_scorer_gl)
  target_link_libraries(frontel_scorer_gl PUBLIC frontel_scorer frontel::common PRIVATE frontel::gl)
  frontel_algorithm_library(frontel_scorer_gl)
  target_link_libraries(frontel_scorer_service PRIVATE frontel_scorer_gl)
  target_compile_definitions(frontel_scorer_service PRIVATE FRONTEL_SCORER_WITH_GL=1)
endif()

add_executable(frontel-scorer main.cc)
frontel_target_defaults(frontel-scorer)
target_link_libraries(frontel-scorer PRIVATE frontel_scorer_service)
