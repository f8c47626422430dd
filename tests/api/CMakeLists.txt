# The public API (embodied/api/perceptron.h) as a robot's process uses it: links ep_api, the
# drivers (the synthetic room's frames) and the model layer (the file's hyper-parameters), so
# that the headers of perception/ and vk/ are out of its reach. The tiny random model of the
# model tests' fixture; frames of the synthetic room at 160x120.
add_executable(test_api test_perceptron.cpp)
target_link_libraries(test_api PRIVATE ep_api ep_drivers ep_model ep_alloc_accounting GTest::gtest_main)
target_compile_definitions(test_api PRIVATE EP_TINY_MODEL_DIR="${CMAKE_BINARY_DIR}/tests/model/tiny")
gtest_discover_tests(test_api DISCOVERY_TIMEOUT 60 TEST_LIST test_api_TESTS
  PROPERTIES FIXTURES_REQUIRED ep_tiny_models TIMEOUT 600)
ep_test_environment(test_api EP_VK_DEVICE=llvmpipe)
