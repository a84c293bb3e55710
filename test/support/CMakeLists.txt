# frontel_test_paths: where the tests and benchmarks find the sources, the
# build and their data (test/data, or FRONTEL_DATA_DIR).
add_library(frontel_test_paths STATIC paths.cc)
target_include_directories(frontel_test_paths PUBLIC "${PROJECT_SOURCE_DIR}/test")
frontel_target_defaults(frontel_test_paths)
