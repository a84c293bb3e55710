# common/sim_world (meshes, scene files, ground-truth sampling, the EGL depth
# renderer) and frontel-sim's camera, noise and scene generator.
frontel_add_test(sim_meshes_test SOURCES sim_meshes_test.cc LIBS frontel_sim_world LABELS unit)
frontel_add_test(sim_scene_loader_test SOURCES sim_scene_loader_test.cc LIBS frontel_sim_world LABELS unit)
frontel_add_test(sim_scene_generator_test SOURCES sim_scene_generator_test.cc LIBS frontel_sim_camera LABELS unit)
frontel_add_test(sim_depth_noise_test SOURCES sim_depth_noise_test.cc LIBS frontel_sim_camera LABELS unit)
frontel_add_test(sim_gaussian_test SOURCES sim_gaussian_test.cc LIBS frontel_sim_camera LABELS unit)
if(FRONTEL_WITH_GL)
  frontel_add_test(sim_depth_renderer_test SOURCES sim_depth_renderer_test.cc LIBS frontel_sim_camera frontel::gl LABELS gl)
endif()

# The simulated arm (trajectory checks, following, ground-truth contacts).
frontel_add_test(arm_driver_test SOURCES arm_driver_test.cc LIBS frontel_sim_arm LABELS unit)
frontel_add_test(arm_state_test SOURCES arm_state_test.cc LIBS frontel_sim_arm LABELS unit)

# The task files describe the cells of their scenes (the executive reads no scene).
frontel_add_test(task_scene_test SOURCES task_scene_test.cc LIBS frontel_sim_world frontel_executive LABELS unit)

# frontel-sim's arm on memq:// (no camera): repeated trajectory ids, ARM_STOP.
if(FRONTEL_WITH_GL)
  frontel_add_test(sim_service_test SOURCES sim_service_test.cc LIBS frontel_sim_service LABELS unit TIMEOUT 60)
endif()
