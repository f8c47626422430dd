# The embodied tool: one file per subcommand.
file(GLOB EP_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/embodied/*.cpp)
add_executable(embodied ${EP_CLI_SOURCES})
target_include_directories(embodied PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(embodied PRIVATE ep_runtime ep_drivers ep_alloc_accounting OpenCV::imgproc OpenCV::imgcodecs)
