ep_test(test_io test_npy.cpp)
# OpenCV's imgcodecs is the reference decoder here (tests only: the runtime does not link it).
ep_test(test_image_codec test_image_codec.cpp)
target_link_libraries(test_image_codec PRIVATE OpenCV::core OpenCV::imgcodecs)
