ep_test(test_nets test_resnet.cpp resnet_cpu.cpp)
