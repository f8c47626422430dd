# Every shader variant of the project. Each op family declares its variants in its own
# <family>.shaders.cmake beside its .comp files; the registry is generated from all of them, so
# adding an op edits no central list.
file(GLOB EP_SHADER_LISTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.shaders.cmake)
list(SORT EP_SHADER_LISTS)
# bench_*.shaders.cmake hold micro-benchmark kernels (bench/) that no runtime path dispatches:
# a build without the benchmarks (the packages') leaves them out of every binary.
if(NOT EP_BUILD_BENCH)
  list(FILTER EP_SHADER_LISTS EXCLUDE REGEX "/bench_[^/]*\\.shaders\\.cmake$")
endif()
foreach(list_file ${EP_SHADER_LISTS})
  include(${list_file})
endforeach()

ep_shader_library(ep_shaders)
