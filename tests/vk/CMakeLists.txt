ep_test(test_vk test_spirv_reflect.cpp test_graph.cpp test_zero_alloc.cpp test_kernel_profile.cpp)
