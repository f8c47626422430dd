# The runtime library, one folder per layer:
#   core/  status values, host arena, allocation accounting, logging
#   vk/    Vulkan context, kernels from embedded SPIR-V, graph planning and recording
#   plan/  lifetime-based memory planner
#   ops/   one op family per file: shader dispatch + scalar CPU reference
add_library(ep_core STATIC
  core/status.cpp
  core/host_arena.cpp
  core/alloc_stats.cpp
  core/log.cpp
  core/process_memory.cpp
)
target_include_directories(ep_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ep_core PUBLIC Threads::Threads)

# Interposers for malloc / operator new; linked only into binaries that report allocations.
add_library(ep_alloc_hooks OBJECT core/alloc_hooks.cpp)
target_include_directories(ep_alloc_hooks PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

#   io/    small file formats (.npy, JSON helpers)
#   model/ model file format and loader
#   nets/, perception/, text/, eval/: networks, pipelines, tokenizer, metrics
# Each folder's .cpp files join the library; adding a file needs no edit here.
file(GLOB EP_RUNTIME_SOURCES CONFIGURE_DEPENDS
  vk/*.cpp plan/*.cpp ops/*.cpp io/*.cpp model/*.cpp nets/*.cpp perception/*.cpp text/*.cpp eval/*.cpp)
add_library(ep_runtime STATIC ${EP_RUNTIME_SOURCES})
target_include_directories(ep_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ep_runtime PUBLIC ep_core ep_shaders Vulkan::Vulkan)
# ops/depth_points.cpp: its float64 reference keeps NOTES.md's operation order, nothing fused.
set_source_files_properties(ops/depth_points.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# ops/image_resize.cpp: the host resize of camera images (bit-exact with the official cv2 path).
target_link_libraries(ep_runtime PRIVATE OpenCV::core OpenCV::imgproc)
# zlib's crc32 checks model files (runtime/model).
find_package(ZLIB REQUIRED)
target_link_libraries(ep_runtime PRIVATE ZLIB::ZLIB Eigen3::Eigen)

# Binaries that report allocation counts link this instead of ep_alloc_hooks directly; in
# sanitizer builds the sanitizer owns malloc, so the hooks are left out.
add_library(ep_alloc_accounting INTERFACE)
if(NOT EP_SANITIZE)
  target_sources(ep_alloc_accounting INTERFACE $<TARGET_OBJECTS:ep_alloc_hooks>)
endif()
target_link_libraries(ep_alloc_accounting INTERFACE ep_core)
