ep_test(test_vk test_spirv_reflect.cpp test_graph.cpp test_zero_alloc.cpp test_kernel_profile.cpp)

# The hazard tracker decides barriers from byte ranges alone: a plain test, no Vulkan device.
add_executable(test_hazard_tracker test_hazard_tracker.cpp)
target_link_libraries(test_hazard_tracker PRIVATE ep_vk GTest::gtest_main)
gtest_discover_tests(test_hazard_tracker DISCOVERY_TIMEOUT 60)
