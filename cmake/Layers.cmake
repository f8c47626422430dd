# One static library per layer, with prefixed includes that make the layer order a build fact.
#
#   ep_layer(vk DEPS ep_core ep_plan Vulkan::Vulkan)
#
# A layer's headers are reached as "embodied/<layer>/<file>.h" through an include root of its
# own (build/layers/<layer>/embodied/<layer> links to the layer's folder). A target sees only the
# roots of the layers it links, so an include of a layer that is not a dependency fails to
# compile: docs/ARCHITECTURE.md's order cannot drift from the code.
include(GNUInstallDirs)
set(EP_LAYER_ROOT ${PROJECT_BINARY_DIR}/layers)

# ep_layer(NAME [DIR folder] [SOURCES files...] [DEPS targets...] [PRIVATE_DEPS targets...])
# DIR defaults to the folder NAME beside the calling CMakeLists.txt; SOURCES to its *.cpp.
function(ep_layer name)
  cmake_parse_arguments(L "" "DIR" "SOURCES;DEPS;PRIVATE_DEPS" ${ARGN})
  if(NOT L_DIR)
    set(L_DIR ${CMAKE_CURRENT_SOURCE_DIR}/${name})
  endif()
  if(NOT L_SOURCES)
    file(GLOB L_SOURCES CONFIGURE_DEPENDS ${L_DIR}/*.cpp)
  endif()
  set(root ${EP_LAYER_ROOT}/${name})
  file(MAKE_DIRECTORY ${root}/embodied)
  if(NOT EXISTS ${root}/embodied/${name})
    file(CREATE_LINK ${L_DIR} ${root}/embodied/${name} SYMBOLIC)
  endif()
  add_library(ep_${name} STATIC ${L_SOURCES})
  target_include_directories(ep_${name} PUBLIC $<BUILD_INTERFACE:${root}>
                                               $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(ep_${name} PUBLIC ${L_DEPS} PRIVATE ${L_PRIVATE_DEPS})
  set_property(GLOBAL APPEND PROPERTY EP_LAYERS ${name})
endfunction()
