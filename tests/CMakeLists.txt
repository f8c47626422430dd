find_package(GTest REQUIRED)
include(GoogleTest)

add_library(ep_test_support STATIC support/vk_fixture.cpp support/parity.cpp)
target_include_directories(ep_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ep_test_support PUBLIC ep_runtime GTest::gtest)

# ep_test(NAME sources...): one gtest binary, registered with CTest.
function(ep_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE ep_test_support ep_alloc_accounting GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
    PROPERTIES ENVIRONMENT "EP_VK_DEVICE=llvmpipe;EP_VK_VALIDATION=1;EP_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
endfunction()

ep_test(test_core core/test_status.cpp core/test_host_arena.cpp core/test_planner.cpp)
ep_test(test_vk vk/test_spirv_reflect.cpp vk/test_graph.cpp)
ep_test(test_ops ops/test_elementwise.cpp)
