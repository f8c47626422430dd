find_package(nlohmann_json 3 REQUIRED)

ep_test(test_perception
  test_box_decode.cpp
  test_rotated_nms.cpp
  test_detection_json.cpp
  nms_case.cpp
  detection_json_reader.cpp)
target_link_libraries(test_perception PRIVATE nlohmann_json::nlohmann_json)
