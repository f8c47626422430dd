# Driver tests: parsers, recorded layouts (on ../shared/data when present), the synthetic room,
find_package(PkgConfig REQUIRED)
add_subdirectory(v4l2_emulator)

# libcamera pulls in lttng-ust, whose start-up waits for a tracing daemon: not in tests.
set(EP_DRIVER_TEST_ENV EP_SOURCE_DIR=${CMAKE_SOURCE_DIR} LTTNG_UST_REGISTER_TIMEOUT=0 LTTNG_UST_WITHOUT_BADDR_STATEDUMP=1)
function(ep_driver_test name)
  ep_test(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE ep_drivers)
  ep_loads_camera_plugins(${name})
  ep_test_environment(${name} ${EP_DRIVER_TEST_ENV})
endfunction()
# the capture queue and shutdown, and each camera driver against a user-space stand-in device.
ep_driver_test(test_drivers_parsers test_parsers.cpp)
target_link_libraries(test_drivers_parsers PRIVATE ep_drivers)
ep_driver_test(test_drivers_recorded test_recorded.cpp)
target_link_libraries(test_drivers_recorded PRIVATE ep_drivers OpenCV::core OpenCV::imgcodecs)
ep_driver_test(test_drivers_synthetic test_synthetic.cpp)
target_link_libraries(test_drivers_synthetic PRIVATE ep_drivers)

# The shutdown test runs this stand-in of the loop binary and signals it.
add_executable(ep_capture_stub capture_stub_main.cpp)
target_link_libraries(ep_capture_stub PRIVATE ep_drivers ep_alloc_accounting)
ep_driver_test(test_drivers_capture test_capture.cpp)
target_link_libraries(test_drivers_capture PRIVATE ep_drivers)
target_compile_definitions(test_drivers_capture PRIVATE EP_CAPTURE_STUB="$<TARGET_FILE:ep_capture_stub>")
add_dependencies(test_drivers_capture ep_capture_stub)

# V4L2: the driver against the emulated device linked in, and v4l2-compliance on the emulator.
if(EP_HAVE_V4L2)
  ep_driver_test(test_drivers_v4l2 test_v4l2.cpp)
  target_link_libraries(test_drivers_v4l2 PRIVATE ep_v4l2_emulator ep_drivers OpenCV::core OpenCV::imgcodecs)
  ep_driver_test(test_v4l2_compliance test_v4l2_compliance.cpp)
  target_compile_definitions(test_v4l2_compliance PRIVATE EP_V4L2_EMULATOR="$<TARGET_FILE:ep_v4l2_emulator>")
  add_dependencies(test_v4l2_compliance ep_v4l2_emulator)
endif()

# OpenNI2: the driver against the synthetic OpenNI2 driver in a private driver folder.
if(EP_HAVE_OPENNI2)
  add_subdirectory(openni2_synth)
  add_executable(test_drivers_openni2 test_openni2.cpp)
  target_link_libraries(test_drivers_openni2 PRIVATE ep_test_support ep_alloc_accounting GTest::gtest_main
                        ep_driver_openni2 ${CMAKE_DL_LIBS})
  ep_loads_camera_plugins(test_drivers_openni2)
  target_compile_definitions(test_drivers_openni2 PRIVATE
    EP_OPENNI2_SYNTH_DRIVER="${EP_OPENNI2_PRIVATE_DIR}/OpenNI2/Drivers/libEpSynthDevice.so.0")
  add_dependencies(test_drivers_openni2 ep_openni2_synth)
  gtest_discover_tests(test_drivers_openni2 DISCOVERY_TIMEOUT 60 TEST_LIST test_drivers_openni2_TESTS)
  ep_test_environment(test_drivers_openni2 ${EP_DRIVER_TEST_ENV} LD_LIBRARY_PATH=${EP_OPENNI2_PRIVATE_DIR})
endif()

# libcamera: builds, links, and the no-camera path.
if(EP_HAVE_LIBCAMERA)
  ep_driver_test(test_drivers_libcamera test_libcamera.cpp)
  target_link_libraries(test_drivers_libcamera PRIVATE ep_driver_libcamera)
  pkg_check_modules(EP_LIBCAMERA_TESTS REQUIRED libcamera)
  target_include_directories(test_drivers_libcamera PRIVATE ${EP_LIBCAMERA_TESTS_INCLUDE_DIRS})
endif()

# `embodied devices`, run as a program.
if(EP_HAVE_V4L2)
  ep_driver_test(test_devices_command test_devices_command.cpp)
  target_compile_definitions(test_devices_command PRIVATE EP_EMBODIED="$<TARGET_FILE:embodied>"
                             EP_V4L2_EMULATOR="$<TARGET_FILE:ep_v4l2_emulator>")
  add_dependencies(test_devices_command embodied ep_v4l2_emulator)
endif()

# A robot without OpenNI2 or libcamera still starts the binary: neither is a dependency of it
# (they are modules, loaded when their scheme is used), and a missing module is a clear refusal.
add_test(NAME embodied_needs_no_camera_library
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_no_camera_libraries.py $<TARGET_FILE:embodied>)
set_tests_properties(embodied_needs_no_camera_library PROPERTIES TIMEOUT 120 ENVIRONMENT "EP_VK_DEVICE=llvmpipe")
