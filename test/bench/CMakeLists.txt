# Benchmarks: ./frontel bench NAME --out FILE runs bin/bench_NAME and writes
# Google Benchmark JSON to FILE.
add_executable(bench_common bench_common.cc)
frontel_target_defaults(bench_common)
target_link_libraries(bench_common PRIVATE frontel::common benchmark::benchmark opencv_imgcodecs)
