find_package(GTest REQUIRED)
# Several tests compare with OpenCV's own image decoder (the runtime does not link it).
if(NOT TARGET OpenCV::imgcodecs)
  message(FATAL_ERROR "the tests need OpenCV's imgcodecs (libopencv-imgcodecs-dev); -DEP_BUILD_TESTS=OFF builds without them")
endif()
include(GoogleTest)

add_library(ep_test_support STATIC support/vk_fixture.cpp support/parity.cpp)
target_include_directories(ep_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ep_test_support PUBLIC ep_runtime GTest::gtest)

# ep_test_environment(NAME VAR=value...): sets the environment of every test discovered in
# binary NAME. (gtest_discover_tests splits list-valued PROPERTIES into separate arguments, so
# only the first variable would survive; this applies the whole list after discovery.)
function(ep_test_environment name)
  set(env_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_environment.cmake)
  set(env "${ARGN}")
  file(WRITE ${env_file} "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES ENVIRONMENT \"${env}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${env_file})
endfunction()

# ep_test(NAME sources...): one gtest binary, registered with CTest.
function(ep_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE ep_test_support ep_alloc_accounting GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 TEST_LIST ${name}_TESTS)
  ep_test_environment(${name} EP_VK_DEVICE=llvmpipe EP_VK_VALIDATION=1 EP_SOURCE_DIR=${CMAKE_SOURCE_DIR})
endfunction()

# One folder per area, each with its own CMakeLists.txt declaring its test binaries.
file(GLOB EP_TEST_AREAS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
list(SORT EP_TEST_AREAS)
foreach(area ${EP_TEST_AREAS})
  get_filename_component(dir ${area} DIRECTORY)
  add_subdirectory(${dir})
endforeach()
