# Benchmarks.
find_package(benchmark REQUIRED)

# Matmul shaders against the measured lavapipe FMA peak, and the load-path micro-benchmarks.
add_executable(bench_matmul bench_matmul.cpp)
target_link_libraries(bench_matmul PRIVATE ep_runtime benchmark::benchmark)
