# Driver tests: parsers, recorded layouts (on ../shared/data when present), the synthetic room,
# the capture queue and shutdown, and each camera driver against a user-space stand-in device.
ep_test(test_drivers_parsers test_parsers.cpp)
target_link_libraries(test_drivers_parsers PRIVATE ep_drivers)
ep_test(test_drivers_recorded test_recorded.cpp)
target_link_libraries(test_drivers_recorded PRIVATE ep_drivers OpenCV::core OpenCV::imgcodecs)
