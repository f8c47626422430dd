# Camera drivers, recorded sequences, poses and the capture side of the loop: library ep_drivers.
# Always built: frames, recorded layouts, manifest, poses, axis alignment, synthetic room, queue.
# Guarded by the packages found: V4L2 (libv4lconvert), OpenNI2, libcamera. A missing package
# leaves a stub whose open() returns kUnsupported naming what the build lacked.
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
  PRIVATE ep_io OpenCV::core OpenCV::imgproc OpenCV::imgcodecs nlohmann_json::nlohmann_json Threads::Threads)

# V4L2 needs only the kernel UAPI headers; libv4lconvert does the pixel conversions.
if(EP_V4LCONVERT_FOUND)
  file(GLOB EP_V4L2_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/v4l2/*.cpp)
  target_sources(ep_drivers PRIVATE ${EP_V4L2_SOURCES})
  target_link_libraries(ep_drivers PRIVATE PkgConfig::EP_V4LCONVERT)
  target_compile_definitions(ep_drivers PUBLIC EP_HAVE_V4L2=1)
endif()
if(EP_OPENNI2_FOUND)
  file(GLOB EP_OPENNI2_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/openni2/*.cpp)
  target_sources(ep_drivers PRIVATE ${EP_OPENNI2_SOURCES})
  target_link_libraries(ep_drivers PRIVATE PkgConfig::EP_OPENNI2)
  target_compile_definitions(ep_drivers PUBLIC EP_HAVE_OPENNI2=1)
endif()
if(EP_LIBCAMERA_FOUND)
  file(GLOB EP_LIBCAMERA_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/libcamera/*.cpp)
  target_sources(ep_drivers PRIVATE ${EP_LIBCAMERA_SOURCES})
  target_link_libraries(ep_drivers PRIVATE PkgConfig::EP_LIBCAMERA)
  target_compile_definitions(ep_drivers PUBLIC EP_HAVE_LIBCAMERA=1)
endif()
message(STATUS "ep_drivers: v4l2=${EP_V4LCONVERT_FOUND} openni2=${EP_OPENNI2_FOUND} libcamera=${EP_LIBCAMERA_FOUND}")
# For the tests: which drivers this build has.
set(EP_HAVE_V4L2 ${EP_V4LCONVERT_FOUND} PARENT_SCOPE)
set(EP_HAVE_OPENNI2 ${EP_OPENNI2_FOUND} PARENT_SCOPE)
set(EP_HAVE_LIBCAMERA ${EP_LIBCAMERA_FOUND} PARENT_SCOPE)
