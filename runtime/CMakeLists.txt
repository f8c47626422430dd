# The runtime: one library per layer (cmake/Layers.cmake), each linking only the layers below
# it in docs/ARCHITECTURE.md; a wrong-direction include fails to compile.
#   core        status values, host arena, allocation accounting, logging
#   plan        lifetime-based memory planner
#   vk          Vulkan context, kernels from embedded SPIR-V, graph planning and recording
#   io          small file formats (.npy, JSON writer, base64, JPEG / PNG images)
#   model       model file format, loader, model definitions
#   ops         one op family per file: shader dispatch + scalar CPU reference
#   nets        networks built from ops
#   text        tokenizer
#   eval        metrics
#   perception  pipelines: frames in, answers out
#   odometry    camera poses from depth alone (on-device ICP), the up direction
#   session     a captured frame (drivers/) as a pipeline's input
#   service     what a deployed process needs beside the pipelines: answers streamed over sockets
#   api         the embeddable library's public face (embodied::Perceptron), over perception
find_package(ZLIB REQUIRED)
find_package(nlohmann_json 3.2 REQUIRED)
find_package(PNG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(EP_TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)

ep_layer(core SOURCES core/status.cpp core/host_arena.cpp core/alloc_stats.cpp core/log.cpp core/process_memory.cpp
         core/utf8.cpp core/half.cpp
         DEPS Threads::Threads)
ep_layer(plan DEPS ep_core)
ep_layer(vk DEPS ep_core Vulkan::Vulkan PRIVATE_DEPS ep_plan ep_shaders)
ep_layer(io DEPS ep_core PRIVATE_DEPS PNG::PNG PkgConfig::EP_TURBOJPEG)
ep_layer(model DEPS ep_core PRIVATE_DEPS ZLIB::ZLIB nlohmann_json::nlohmann_json)
ep_layer(ops DEPS ep_vk PRIVATE_DEPS OpenCV::core OpenCV::imgproc)
ep_layer(nets DEPS ep_ops)
ep_layer(text DEPS ep_core PRIVATE_DEPS nlohmann_json::nlohmann_json)
ep_layer(eval DEPS ep_core Eigen3::Eigen)
ep_layer(perception DEPS ep_nets ep_model ep_io PRIVATE_DEPS ep_text Eigen3::Eigen)
ep_layer(odometry DEPS ep_ops Eigen3::Eigen)
ep_layer(session DEPS ep_perception ep_drivers ep_odometry)
ep_layer(service DEPS ep_core)
# Only ep_core's headers are public: a consumer of the api sees embodied/core/status.h and no
# other layer (its header includes nothing else of the project).
ep_layer(api DEPS ep_core PRIVATE_DEPS ep_perception)

# ops/depth_points.cpp: its float64 reference keeps NOTES.md's operation order, nothing fused.
set_source_files_properties(ops/depth_points.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)

# Every layer at once, for the tools, tests and benchmarks (not for the layers themselves).
add_library(ep_runtime INTERFACE)
target_link_libraries(ep_runtime INTERFACE ep_perception ep_odometry ep_text ep_eval ep_io ep_model ep_nets ep_ops ep_vk ep_plan ep_core)

# Interposers for malloc / operator new; linked only into binaries that report allocations.
add_library(ep_alloc_hooks OBJECT core/alloc_hooks.cpp)
target_link_libraries(ep_alloc_hooks PUBLIC ep_core)

# Binaries that report allocation counts link this instead of ep_alloc_hooks directly; in
# sanitizer builds the sanitizer owns malloc, so the hooks are left out.
add_library(ep_alloc_accounting INTERFACE)
if(NOT EP_SANITIZE)
  target_sources(ep_alloc_accounting INTERFACE $<TARGET_OBJECTS:ep_alloc_hooks>)
endif()
target_link_libraries(ep_alloc_accounting INTERFACE ep_core)

# The embeddable library as one archive, libembodied-perceptron.a: the api layer and every layer
# it links, for a robot's own process (installed with its headers, a CMake package config and a
# pkg-config file, component dev: packaging/CMakeLists.txt). Its link interface names the
# system libraries by their -dev packages' names, for the installed tree.
set(EP_LIBRARY_LAYERS api perception nets ops vk plan shaders io model text core)
add_library(embodied_perceptron STATIC)
foreach(layer ${EP_LIBRARY_LAYERS})
  target_sources(embodied_perceptron PRIVATE $<TARGET_OBJECTS:ep_${layer}>)
endforeach()
set_target_properties(embodied_perceptron PROPERTIES OUTPUT_NAME embodied-perceptron EXPORT_NAME embodied
                      LINKER_LANGUAGE CXX)
target_include_directories(embodied_perceptron INTERFACE $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(embodied_perceptron INTERFACE cxx_std_17)
set(EP_LIBRARY_SYSTEM_LIBS opencv_imgproc opencv_core vulkan turbojpeg png z)
target_link_libraries(embodied_perceptron INTERFACE "$<INSTALL_INTERFACE:${EP_LIBRARY_SYSTEM_LIBS}>" Threads::Threads)
# A sanitized archive needs the sanitizers' run-time in whatever links it.
set(EP_LIBRARY_LINK_OPTIONS "")
if(EP_SANITIZE)
  set(EP_LIBRARY_LINK_OPTIONS -fsanitize=address,undefined)
  target_link_options(embodied_perceptron INTERFACE ${EP_LIBRARY_LINK_OPTIONS})
endif()
set(EP_LIBRARY_SYSTEM_LIBS ${EP_LIBRARY_SYSTEM_LIBS} PARENT_SCOPE)
set(EP_LIBRARY_LINK_OPTIONS ${EP_LIBRARY_LINK_OPTIONS} PARENT_SCOPE)
