# The user-space V4L2 device used by the V4L2 driver tests and checked with v4l2-compliance.
add_library(ep_v4l2_emulator SHARED v4l2_emulator.cpp)
target_include_directories(ep_v4l2_emulator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ep_v4l2_emulator PRIVATE ${CMAKE_DL_LIBS} Threads::Threads)
