# frontel-eval: the reconstruction figures of a run (paper and ground truth).
#   frontel_eval          the metrics and the per-task evaluator (no bus)
#   frontel_eval_service  the bus adapter (subscriptions, input log, outputs)
#   frontel-eval          the program (live on the bus, or offline from a log)
find_package(nlohmann_json REQUIRED)
add_library(frontel_eval src/point_grid.cc src/metrics.cc src/evaluator.cc src/plot.cc src/compare.cc)
frontel_target_defaults(frontel_eval)
target_include_directories(frontel_eval PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(frontel_eval PUBLIC frontel::sim_world PRIVATE nlohmann_json::nlohmann_json opencv_imgproc
                                                                  opencv_imgcodecs)
frontel_algorithm_library(frontel_eval)

add_library(frontel_eval_service service/eval_node.cc)
frontel_target_defaults(frontel_eval_service)
target_include_directories(frontel_eval_service PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(frontel_eval_service PUBLIC frontel_eval frontel::bus)

add_executable(frontel-eval main.cc)
frontel_target_defaults(frontel-eval)
target_link_libraries(frontel-eval PRIVATE frontel_eval_service)
