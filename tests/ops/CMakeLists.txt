# One parity test file per op family; all in one binary so lavapipe starts once.
file(GLOB EP_OP_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
# volume_conv.cpp: the set-up the dense 3D convolution tests share.
ep_test(test_ops ${EP_OP_TESTS} volume_conv.cpp)
# test_depth_points.cpp decodes a real 16-bit depth PNG as the reference does (cv2.imread).
target_link_libraries(test_ops PRIVATE OpenCV::core OpenCV::imgcodecs)
# Its crafted float64 cases compare explicit fma() with separate products: nothing may be fused.
set_source_files_properties(test_depth_points.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
