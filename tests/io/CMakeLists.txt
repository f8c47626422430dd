ep_test(test_io test_npy.cpp)
