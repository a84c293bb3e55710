frontel_add_test(scorer_cpu_splatter_test SOURCES cpu_splatter_test.cc LIBS frontel_scorer LABELS unit)
frontel_add_test(scorer_level_of_detail_test SOURCES level_of_detail_test.cc LIBS frontel_scorer LABELS unit)
frontel_add_test(scorer_backend_test SOURCES score_backend_test.cc LIBS frontel_scorer LABELS unit)
frontel_add_test(scorer_service_test SOURCES scorer_service_test.cc LIBS frontel_scorer_service LABELS unit TIMEOUT 60)
frontel_add_test(scorer_roll_sharing_test SOURCES roll_sharing_test.cc LIBS frontel_scorer frontel::tsdf LABELS unit TIMEOUT 60)
if(FRONTEL_WITH_GL)
  frontel_add_test(scorer_gl_splatter_test SOURCES gl_splatter_test.cc LIBS frontel_scorer_gl LABELS gl TIMEOUT 60)
  # The gain's GLSL (shaders/scorer_gain.glsl) against its C++ (common/gain.h).
  frontel_add_test(scorer_gain_glsl_test SOURCES gain_glsl_test.cc LIBS frontel::gl frontel::common LABELS gl TIMEOUT 60)
endif()
if(FRONTEL_WITH_GL)
  # The service tests' fixture with the gl backend tests switched on.
  frontel_add_test(scorer_service_gl_test SOURCES scorer_service_test.cc LIBS frontel_scorer_service LABELS gl
                   ARGS --gtest_filter=*Gl*:*Auto* TIMEOUT 60)
  target_compile_definitions(scorer_service_gl_test PRIVATE FRONTEL_SCORER_TEST_GL=1)
endif()
frontel_add_test(scorer_image_cli_test SOURCES image_cli_test.cc LIBS frontel::map_model LABELS unit TIMEOUT 60)
add_dependencies(scorer_image_cli_test frontel-scorer)
frontel_add_test(scorer_render_follower_test SOURCES render_follower_test.cc LIBS frontel_scorer_service frontel::map_sync
                 opencv_imgcodecs LABELS unit TIMEOUT 60)
