cmake_minimum_required(VERSION 3.25)
project(frontel VERSION 0.1.0 DESCRIPTION "Surfel-based next-best-view planning on LCM" LANGUAGES CXX)

option(FRONTEL_BUILD_TESTS "Build the tests" ON)
option(FRONTEL_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(FRONTEL_WITH_GL "Build the EGL/OpenGL parts" ON)
# Sanitizer builds (README "Fuzzing and sanitizers"): a list such as
# "address;undefined" instruments every target of the build, ours and the
# generated ones alike, so it is the one place such flags are set.
set(FRONTEL_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address;undefined (empty: none)")
# The libFuzzer targets of test/fuzz (clang only): every library gets
# libFuzzer's coverage instrumentation, the fuzz_* programs its main.
option(FRONTEL_BUILD_FUZZERS "Build the libFuzzer targets (clang)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
# ccache (from scripts/setup.sh) keeps rebuilds of fresh clones, CI's
# included, short on a 2-core machine.
find_program(FRONTEL_CCACHE ccache)
if(FRONTEL_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${FRONTEL_CCACHE}")
endif()

if(FRONTEL_SANITIZE)
  list(JOIN FRONTEL_SANITIZE "," _frontel_sanitizers)
  # -O1 and frame pointers: readable stacks at a bearable speed; a finding
  # stops the program (UBSan would otherwise print and go on, and the test pass).
  add_compile_options(-fsanitize=${_frontel_sanitizers} -fno-sanitize-recover=all -fno-omit-frame-pointer -O1 -g)
  add_link_options(-fsanitize=${_frontel_sanitizers} -fno-sanitize-recover=all)
endif()
if(FRONTEL_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "FRONTEL_BUILD_FUZZERS needs clang (CXX=clang++); this is ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(FrontelTargets)
include(FrontelArchitecture)
include(FrontelLcmTypes)

find_package(LCM 1.3 REQUIRED)
find_package(Java COMPONENTS Development)
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(yaml-cpp REQUIRED)

add_subdirectory(lcmtypes)
add_subdirectory(common)
add_subdirectory(services)
add_subdirectory(procman)
frontel_check_algorithm_libraries()  # no algorithm library links LCM

if(FRONTEL_BUILD_TESTS OR FRONTEL_BUILD_BENCHMARKS)
  add_subdirectory(test/support)  # frontel_test_paths: where tests and benchmarks find their data
endif()
if(FRONTEL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(FrontelTesting)
  add_subdirectory(test)
endif()
if(FRONTEL_BUILD_FUZZERS AND NOT FRONTEL_BUILD_TESTS)
  add_subdirectory(test/fuzz)  # the libFuzzer programs alone (build-fuzz/)
endif()
if(FRONTEL_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(test/bench)
endif()
