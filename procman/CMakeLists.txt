# Process supervision, wire-compatible with procman (README.md): the deputy
# and sheriff libraries and their two programs.
find_package(OpenSSL REQUIRED COMPONENTS Crypto)

add_library(frontel_procman
  src/deputy.cc
  src/exec_string.cc
  src/options.cc
  src/output_logs.cc
  src/proc_usage.cc
  src/programs.cc
  src/sheriff.cc
  src/sheriff_config.cc
  src/shepherd.cc
  src/signing.cc)
add_library(frontel::procman ALIAS frontel_procman)
frontel_target_defaults(frontel_procman)
target_include_directories(frontel_procman
  PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include"
  PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
target_link_libraries(frontel_procman
  PUBLIC frontel::bus procman_lcmtypes
  PRIVATE OpenSSL::Crypto util)

add_executable(frontel-deputy deputy_main.cc)
frontel_target_defaults(frontel-deputy)
target_link_libraries(frontel-deputy PRIVATE frontel::procman)

add_executable(frontel-sheriff sheriff_main.cc)
frontel_target_defaults(frontel-sheriff)
target_link_libraries(frontel-sheriff PRIVATE frontel::procman)
