find_package(nlohmann_json 3 REQUIRED)

ep_test(test_perception
  test_box_decode.cpp
  test_rotated_nms.cpp
  test_radix_sort.cpp
  test_detection_json.cpp
  test_occupancy_json.cpp
  nms_case.cpp
  detection_json_reader.cpp)
target_link_libraries(test_perception PRIVATE nlohmann_json::nlohmann_json)

# Cross-check against a numpy statement of the same semantics (postprocess_oracle.py), driven by
# Debian's python3 through a small command-line front end.
add_executable(ep_postprocess_tool postprocess_tool.cpp)
target_link_libraries(ep_postprocess_tool PRIVATE ep_runtime)
add_test(NAME perception_postprocess_matches_numpy
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_postprocess.py
          --tool $<TARGET_FILE:ep_postprocess_tool>)
set_tests_properties(perception_postprocess_matches_numpy PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120)

# The continuous detector over many frames at tiny widths (the tiny model of the model tests'
# fixture, the synthetic room at 160x120): zero allocations after the first frame, bad frames
# refused without changing the state, frames without depth accepted and counted.
add_executable(test_detector_frames test_detector_frames.cpp)
target_include_directories(test_detector_frames PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(test_detector_frames PRIVATE ep_test_support ep_session ep_alloc_accounting GTest::gtest_main)
target_compile_definitions(test_detector_frames PRIVATE EP_TINY_MODEL_DIR="${CMAKE_BINARY_DIR}/tests/model/tiny")
gtest_discover_tests(test_detector_frames DISCOVERY_TIMEOUT 60 TEST_LIST test_detector_frames_TESTS
  PROPERTIES FIXTURES_REQUIRED ep_tiny_models TIMEOUT 600)
ep_test_environment(test_detector_frames EP_VK_DEVICE=llvmpipe EP_VK_VALIDATION=1 EP_SOURCE_DIR=${CMAKE_SOURCE_DIR})

# The incremental pipeline against the same pipeline recomputing every row, frame by frame over
# a walk through rendered rooms at tiny widths (window wrap-around, eviction, binding pruning):
# the detector's answers and fused levels, the grounder's fused levels and visual tokens.
add_executable(test_incremental_exactness test_incremental_exactness.cpp)
target_include_directories(test_incremental_exactness PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(test_incremental_exactness PRIVATE ep_test_support ep_session ep_drivers ep_alloc_accounting GTest::gtest_main)
target_compile_definitions(test_incremental_exactness PRIVATE EP_TINY_MODEL_DIR="${CMAKE_BINARY_DIR}/tests/model/tiny")
gtest_discover_tests(test_incremental_exactness DISCOVERY_TIMEOUT 60 TEST_LIST test_incremental_exactness_TESTS
  PROPERTIES FIXTURES_REQUIRED ep_tiny_models TIMEOUT 900)
ep_test_environment(test_incremental_exactness EP_VK_DEVICE=llvmpipe EP_VK_VALIDATION=1 EP_SOURCE_DIR=${CMAKE_SOURCE_DIR})
