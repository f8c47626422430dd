# The synthetic OpenNI2 driver and the private folder OpenNI2 loads it from:
#   openni2_private/libOpenNI2.so.0 (a copy of the system library: OpenNI2 looks for drivers
#   next to the library it was loaded from) and openni2_private/OpenNI2/Drivers/libEpSynthDevice.so.0.
set(EP_OPENNI2_PRIVATE_DIR ${CMAKE_CURRENT_BINARY_DIR}/openni2_private PARENT_SCOPE)
set(private ${CMAKE_CURRENT_BINARY_DIR}/openni2_private)
find_library(EP_OPENNI2_LIBRARY NAMES libOpenNI2.so.0 OpenNI2)
get_filename_component(openni2_real ${EP_OPENNI2_LIBRARY} REALPATH)
file(MAKE_DIRECTORY ${private}/OpenNI2/Drivers)
configure_file(${openni2_real} ${private}/libOpenNI2.so.0 COPYONLY)

add_library(ep_openni2_synth MODULE synth_driver.cpp)
find_package(PkgConfig REQUIRED)
pkg_check_modules(EP_OPENNI2_TESTS REQUIRED libopenni2)
target_include_directories(ep_openni2_synth PRIVATE ${EP_OPENNI2_TESTS_INCLUDE_DIRS})
target_link_libraries(ep_openni2_synth PRIVATE Threads::Threads)
set_target_properties(ep_openni2_synth PROPERTIES OUTPUT_NAME EpSynthDevice PREFIX lib SUFFIX .so.0
                      LIBRARY_OUTPUT_DIRECTORY ${private}/OpenNI2/Drivers)
