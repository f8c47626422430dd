find_package(nlohmann_json 3 REQUIRED)

ep_test(test_perception
  test_box_decode.cpp
  test_rotated_nms.cpp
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
