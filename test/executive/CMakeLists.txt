frontel_add_test(motion_test SOURCES motion_test.cc LIBS frontel_executive frontel_sim_arm LABELS unit)
frontel_add_test(planning_test SOURCES planning_test.cc LIBS frontel_executive frontel_sim_arm LABELS unit TIMEOUT 120)
frontel_add_test(nbv_loop_test SOURCES nbv_loop_test.cc LIBS frontel_executive LABELS unit)
frontel_add_test(nbv_task_test SOURCES nbv_task_test.cc
  LIBS frontel_executive_service frontel::map_sync LABELS unit TIMEOUT 120)
frontel_add_test(nbv_bus_test SOURCES nbv_bus_test.cc LIBS frontel_executive_service procman_lcmtypes
  LABELS bus slow TIMEOUT 600)
if(FRONTEL_WITH_GL)
  frontel_add_test(prediction_test SOURCES prediction_test.cc
    LIBS frontel_executive_service frontel::tsdf frontel_scorer frontel_sim_camera LABELS gl TIMEOUT 120)
endif()
find_package(nlohmann_json REQUIRED)
frontel_add_test(hold_when_done_test SOURCES hold_when_done_test.cc LIBS frontel_executive_service LABELS unit)
frontel_add_test(chaos_bus_test SOURCES chaos_bus_test.cc LIBS nlohmann_json::nlohmann_json
  LABELS bus slow chaos TIMEOUT 400)
# The task on four network namespaces joined by a bridge, through
# config/procman/multi_host.cfg (issue 20 item 3); needs root in the private
# namespace (veth, bridge, nested namespaces), as `frontel isolated` gives.
frontel_add_test(multi_host_bus_test SOURCES multi_host_bus_test.cc
  LIBS frontel_executive_service nlohmann_json::nlohmann_json LABELS bus TIMEOUT 400)
# kdl_linkage.h's check where it must fire: a program whose link options load
# Debian's OMPL ahead of KDL (options come before every library on the line).
frontel_add_test(kdl_linkage_test
  SOURCES kdl_linkage_test.cc ${PROJECT_SOURCE_DIR}/services/executive/src/kdl_linkage.cc LABELS unit)
target_include_directories(kdl_linkage_test PRIVATE ${PROJECT_SOURCE_DIR}/services/executive/include)
target_link_libraries(kdl_linkage_test PRIVATE Eigen3::Eigen ${CMAKE_DL_LIBS})
target_link_options(kdl_linkage_test PRIVATE "SHELL:-Wl,--push-state,--no-as-needed -lompl -lorocos-kdl -Wl,--pop-state")
