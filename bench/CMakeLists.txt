# Benchmarks (Google Benchmark). Figures are printed beside the device's measured FMA peak.
find_package(benchmark REQUIRED)
add_library(ep_bench_support STATIC bench_support.cpp)
target_include_directories(ep_bench_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ep_bench_support PUBLIC ep_runtime benchmark::benchmark)

add_executable(bench_conv2d bench_conv2d.cpp)
target_link_libraries(bench_conv2d PRIVATE ep_bench_support)

# Sparse convolution at MinkResNet34 / FCAF3D shapes, texel and storage-buffer reads.
add_executable(bench_sparse_conv bench_sparse_conv.cpp)
target_link_libraries(bench_sparse_conv PRIVATE ep_bench_support)

# Dense 3D convolution at occupancy-neck shapes, texel and storage-buffer input reads.
add_executable(bench_conv3d bench_conv3d.cpp)
target_link_libraries(bench_conv3d PRIVATE ep_bench_support)

# Matmul shaders against the measured lavapipe FMA peak, and the load-path micro-benchmarks.
add_executable(bench_matmul bench_matmul.cpp)
target_link_libraries(bench_matmul PRIVATE ep_runtime benchmark::benchmark)

# Host-side NMS of the detection head (no device needed).
add_executable(bench_rotated_nms bench_rotated_nms.cpp)
target_link_libraries(bench_rotated_nms PRIVATE ep_runtime benchmark::benchmark)

# Depth to points on the device.
add_executable(bench_depth_points bench_depth_points.cpp)
target_link_libraries(bench_depth_points PRIVATE ep_bench_support)

# The encoders (ResNet50, MinkResNet34) per block with seeded random weights from the test
# networks' generators; bench/run_encoders.sh runs it beside the PyTorch reference.
add_executable(bench_encoders bench_encoders.cpp ${CMAKE_SOURCE_DIR}/tests/nets/resnet_cpu.cpp
                              ${CMAKE_SOURCE_DIR}/tests/nets/mink_cpu.cpp)
target_include_directories(bench_encoders PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_link_libraries(bench_encoders PRIVATE ep_bench_support)

# Per-prompt latency of the grounder (tokenizer, text encoder, decoder) and its memory.
add_executable(bench_grounding bench_grounding.cpp)
target_link_libraries(bench_grounding PRIVATE ep_runtime)
