# Benchmarks (Google Benchmark). Figures are printed beside the device's measured FMA peak.
find_package(benchmark REQUIRED)
add_library(ep_bench_support STATIC bench_support.cpp)
target_include_directories(ep_bench_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ep_bench_support PUBLIC ep_runtime benchmark::benchmark)

add_executable(bench_conv2d bench_conv2d.cpp)
target_link_libraries(bench_conv2d PRIVATE ep_bench_support)

add_executable(bench_depth_points bench_depth_points.cpp)
target_link_libraries(bench_depth_points PRIVATE ep_bench_support)
