# Model files. A CTest fixture makes tiny random checkpoints and converts them (Python); the
# loader's corrupted-file matrix (C++) and the converter round trip (Python) use them.
set(EP_TINY_MODELS ${CMAKE_CURRENT_BINARY_DIR}/tiny)
add_test(NAME model_make_tiny
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/make_tiny_models.py ${EP_TINY_MODELS})
set_tests_properties(model_make_tiny PROPERTIES FIXTURES_SETUP ep_tiny_models TIMEOUT 300)

# Compares a model file with the tensors the converter dumped (bit-exact fp32, fp16 rounding).
add_executable(model_roundtrip_check model_roundtrip_check.cpp)
target_link_libraries(model_roundtrip_check PRIVATE ep_runtime)

add_test(NAME model_convert
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_convert.py ${EP_TINY_MODELS}
                 $<TARGET_FILE:model_roundtrip_check> $<TARGET_FILE:embodied>)
set_tests_properties(model_convert PROPERTIES FIXTURES_REQUIRED ep_tiny_models TIMEOUT 300)

# Not ep_test(): these gtests need the fixture's files.
add_executable(test_model_file test_model_file.cpp)
target_link_libraries(test_model_file PRIVATE ep_test_support ep_alloc_accounting GTest::gtest_main)
target_compile_definitions(test_model_file PRIVATE EP_TINY_MODEL_DIR="${EP_TINY_MODELS}")
gtest_discover_tests(test_model_file DISCOVERY_TIMEOUT 60
  PROPERTIES FIXTURES_REQUIRED ep_tiny_models ENVIRONMENT "EP_SOURCE_DIR=${CMAKE_SOURCE_DIR}")
