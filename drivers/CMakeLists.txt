# Camera drivers, recorded sequences, poses and the capture side of the loop: library ep_drivers.
# Always built: frames, recorded layouts, manifest, poses, axis alignment, synthetic room, queue.
# Guarded by the packages found: V4L2 (libv4lconvert), OpenNI2, libcamera (the last two as
# modules loaded at run time). A missing package leaves the scheme's open() returning
# kUnsupported naming what the build lacked.
find_package(PkgConfig REQUIRED)
find_package(nlohmann_json 3.2 REQUIRED)
pkg_check_modules(EP_V4LCONVERT IMPORTED_TARGET libv4lconvert)
pkg_check_modules(EP_OPENNI2 IMPORTED_TARGET libopenni2)
pkg_check_modules(EP_LIBCAMERA IMPORTED_TARGET libcamera)

file(GLOB EP_DRIVER_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/pose/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/recorded/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/align/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/synthetic/*.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/capture/*.cpp)
# Included as "embodied/drivers/<file>.h" (cmake/Layers.cmake).
ep_layer(drivers DIR ${CMAKE_CURRENT_SOURCE_DIR} SOURCES ${EP_DRIVER_SOURCES})
# The built axis alignment is bit-exact with the reference: no fused multiply-adds.
target_compile_options(ep_drivers PRIVATE -ffp-contract=off)
target_link_libraries(ep_drivers
  PUBLIC ep_core Eigen3::Eigen
  PRIVATE ep_io OpenCV::core OpenCV::imgproc nlohmann_json::nlohmann_json Threads::Threads)

# V4L2 needs only the kernel UAPI headers; libv4lconvert does the pixel conversions.
if(EP_V4LCONVERT_FOUND)
  file(GLOB EP_V4L2_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/*.cpp)
  target_sources(ep_drivers PRIVATE ${EP_V4L2_SOURCES})
  target_link_libraries(ep_drivers PRIVATE PkgConfig::EP_V4LCONVERT)
  target_compile_definitions(ep_drivers PUBLIC EP_HAVE_V4L2=1)
endif()

# OpenNI2 and libcamera (some 20 libraries between them) are modules the binary loads when their
# scheme is first used (plugin/plugin_loader.h), so that it starts on a robot without them. Each
# driver is a static library (its tests link it directly) and a module around it.
set(EP_PLUGIN_DIR ${CMAKE_BINARY_DIR}/plugins)
set(EP_PLUGIN_INSTALL_SUBDIR ${CMAKE_INSTALL_LIBDIR}/embodied-perceptron)
set(EP_PLUGIN_INSTALL_DIR ${CMAKE_INSTALL_FULL_LIBDIR}/embodied-perceptron)
target_sources(ep_drivers PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/plugin/plugin_loader.cpp)
target_link_libraries(ep_drivers PRIVATE ${CMAKE_DL_LIBS})
# A packaged binary searches only where its packages install the modules.
target_compile_definitions(ep_drivers PUBLIC
  EP_PLUGIN_BUILD_ID="${PROJECT_VERSION} ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION} ${CMAKE_BUILD_TYPE}"
  PRIVATE EP_PLUGIN_INSTALL_DIR="${EP_PLUGIN_INSTALL_DIR}")
if(EP_BUILD_TREE_PATHS)
  target_compile_definitions(ep_drivers PRIVATE EP_PLUGIN_BUILD_DIR="${EP_PLUGIN_DIR}")
endif()
set(EP_CAMERA_PLUGINS "")
# ep_camera_driver(NAME PKG_TARGET): ep_driver_NAME (static) and the module libep_camera_NAME.so.
function(ep_camera_driver name pkg)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${name}/*.cpp)
  list(FILTER sources EXCLUDE REGEX "_plugin\\.cpp$")
  add_library(ep_driver_${name} STATIC ${sources})
  target_compile_options(ep_driver_${name} PRIVATE -ffp-contract=off)
  target_link_libraries(ep_driver_${name} PUBLIC ep_drivers PRIVATE ${pkg} Eigen3::Eigen OpenCV::core OpenCV::imgproc)
  add_library(ep_camera_${name} MODULE ${CMAKE_CURRENT_SOURCE_DIR}/${name}/${name}_plugin.cpp)
  target_link_libraries(ep_camera_${name} PRIVATE ep_driver_${name})
  set_target_properties(ep_camera_${name} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${EP_PLUGIN_DIR} PREFIX "lib")
  # Installed where the loader looks (EP_PLUGIN_INSTALL_DIR), in a package of its own.
  install(TARGETS ep_camera_${name} LIBRARY DESTINATION ${EP_PLUGIN_INSTALL_SUBDIR} COMPONENT ${name})
  set(EP_CAMERA_PLUGINS ${EP_CAMERA_PLUGINS} ep_camera_${name} PARENT_SCOPE)
endfunction()
if(EP_OPENNI2_FOUND)
  ep_camera_driver(openni2 PkgConfig::EP_OPENNI2)
  target_compile_definitions(ep_drivers PUBLIC EP_HAVE_OPENNI2=1)
endif()
if(EP_LIBCAMERA_FOUND)
  ep_camera_driver(libcamera PkgConfig::EP_LIBCAMERA)
  target_compile_definitions(ep_drivers PUBLIC EP_HAVE_LIBCAMERA=1)
endif()
set(EP_CAMERA_PLUGINS ${EP_CAMERA_PLUGINS} PARENT_SCOPE)
# ep_loads_camera_plugins(TARGET): an executable that may open those schemes. It exports its
# symbols so that a module binds to the executable's one copy of the runtime's state (log level,
# allocation accounting), and the modules are built with it.
function(ep_loads_camera_plugins target)
  set_target_properties(${target} PROPERTIES ENABLE_EXPORTS ON)
  if(EP_CAMERA_PLUGINS)
    add_dependencies(${target} ${EP_CAMERA_PLUGINS})
  endif()
endfunction()
message(STATUS "ep_drivers: v4l2=${EP_V4LCONVERT_FOUND} openni2=${EP_OPENNI2_FOUND} libcamera=${EP_LIBCAMERA_FOUND}")
# For the tests: which drivers this build has.
set(EP_HAVE_V4L2 ${EP_V4LCONVERT_FOUND} PARENT_SCOPE)
set(EP_PLUGIN_INSTALL_SUBDIR ${EP_PLUGIN_INSTALL_SUBDIR} PARENT_SCOPE)
set(EP_HAVE_OPENNI2 ${EP_OPENNI2_FOUND} PARENT_SCOPE)
set(EP_HAVE_LIBCAMERA ${EP_LIBCAMERA_FOUND} PARENT_SCOPE)
