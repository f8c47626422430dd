ep_test(test_nets test_resnet.cpp resnet_cpu.cpp test_mink_resnet.cpp mink_cpu.cpp test_imvoxel_neck.cpp test_conv3d_layer.cpp)
