# The odometry layer: the up direction, the tracker on real and generated sequences, tracking
# loss, and its fixed memory. Real data from ../shared/data (skipped when absent).
set(EP_ODOMETRY_TEST_ENV EP_SOURCE_DIR=${CMAKE_SOURCE_DIR} EP_VK_DEVICE=llvmpipe EP_VK_VALIDATION=1)
ep_test(test_odometry test_up_estimate.cpp test_tracker.cpp test_tracking_checks.cpp)
target_link_libraries(test_odometry PRIVATE ep_odometry ep_drivers)
ep_test_environment(test_odometry ${EP_ODOMETRY_TEST_ENV})
