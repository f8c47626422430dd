# Every shader variant of the project. Each op family declares its variants in its own
# <family>.shaders.cmake beside its .comp files; the registry is generated from all of them, so
# adding an op edits no central list.
file(GLOB EP_SHADER_LISTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.shaders.cmake)
list(SORT EP_SHADER_LISTS)
foreach(list_file ${EP_SHADER_LISTS})
  include(${list_file})
endforeach()

ep_shader_library(ep_shaders)
