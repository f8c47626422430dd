# The embodied tool: one file per subcommand; bench/ holds the pieces of `embodied bench`.
# Command lines are read with CLI11 (tools/embodied/command_line.h).
find_package(nlohmann_json 3.2 REQUIRED)
find_package(CLI11 2.1 REQUIRED CONFIG)
file(GLOB EP_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/embodied/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/embodied/bench/*.cpp)
add_executable(embodied ${EP_CLI_SOURCES})
target_include_directories(embodied PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(embodied PRIVATE ep_runtime ep_session ep_drivers ep_alloc_accounting nlohmann_json::nlohmann_json CLI11::CLI11 OpenCV::core OpenCV::imgproc OpenCV::imgcodecs)
# `embodied bench` generates its default model with the scripts of this source tree
# (EP_SOURCE_DIR in the environment overrides).
target_compile_definitions(embodied PRIVATE EP_PROJECT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
