# .npy files: numpy writes the fixture's files (every dtype, the format versions, files to refuse);
# the reader is tested against them, and numpy reads back what the writer wrote.
set(EP_NUMPY_DIR ${CMAKE_CURRENT_BINARY_DIR}/numpy_files)
add_test(NAME io_numpy_files COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/write_numpy_files.py ${EP_NUMPY_DIR})
set_tests_properties(io_numpy_files PROPERTIES FIXTURES_SETUP numpy_files TIMEOUT 120)

add_executable(test_io test_npy.cpp)
target_link_libraries(test_io PRIVATE ep_test_support ep_alloc_accounting GTest::gtest_main)
gtest_discover_tests(test_io DISCOVERY_TIMEOUT 60
  PROPERTIES FIXTURES_REQUIRED numpy_files ENVIRONMENT "EP_NUMPY_DIR=${EP_NUMPY_DIR}")
