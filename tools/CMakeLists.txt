# The embodied tool: one file per subcommand.
file(GLOB EP_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/embodied/*.cpp)
add_executable(embodied ${EP_CLI_SOURCES})
target_include_directories(embodied PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(embodied PRIVATE ep_runtime ep_drivers ep_alloc_accounting)
# --task occupancy writes PNGs (OpenCV) and plans from model definitions (JSON).
find_package(nlohmann_json 3.2 REQUIRED)
target_link_libraries(embodied PRIVATE OpenCV::core OpenCV::imgproc OpenCV::imgcodecs nlohmann_json::nlohmann_json)
