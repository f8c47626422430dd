# The embodied tool: one file per subcommand; bench/ holds the pieces of `embodied bench`.
# Command lines are read with CLI11 (tools/embodied/command_line.h).
find_package(nlohmann_json 3.2 REQUIRED)
find_package(CLI11 2.1 REQUIRED CONFIG)
file(GLOB EP_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/embodied/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/embodied/bench/*.cpp)
add_executable(embodied ${EP_CLI_SOURCES})
target_include_directories(embodied PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(embodied PRIVATE ep_runtime ep_session ep_service ep_drivers ep_alloc_accounting nlohmann_json::nlohmann_json CLI11::CLI11 OpenCV::core OpenCV::imgproc)
# `embodied bench` generates its default model with the scripts of this source tree, or, when
# the build tree's paths are left out (packages), with the installed ones (EP_SOURCE_DIR in the
# environment overrides).
if(EP_BUILD_TREE_PATHS)
  target_compile_definitions(embodied PRIVATE EP_PROJECT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
ep_loads_camera_plugins(embodied)
# An installed `embodied` finds its data relative to itself (installed_data.h).
file(RELATIVE_PATH EP_DATA_DIR_FROM_BINDIR ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_DATADIR}/embodied-perceptron)
target_compile_definitions(embodied PRIVATE EP_DATA_DIR_FROM_BINDIR="${EP_DATA_DIR_FROM_BINDIR}")

# Installed: the binary (component runtime); the model scripts and the PyTorch reference
# (component tools) under share/embodied-perceptron/tools, beside the model definitions they read
# (../models), with a wrapper per command in bin/.
install(TARGETS embodied RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT runtime)
set(EP_TOOLS_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/embodied-perceptron/tools)
install(PROGRAMS convert_checkpoint.py make_random_checkpoint.py DESTINATION ${EP_TOOLS_INSTALL_DIR} COMPONENT tools)
install(FILES model_defs.py model_file.py DESTINATION ${EP_TOOLS_INSTALL_DIR} COMPONENT tools)
install(DIRECTORY reference DESTINATION ${EP_TOOLS_INSTALL_DIR} COMPONENT tools
        PATTERN "__pycache__" EXCLUDE PATTERN "*.sh" EXCLUDE)
# ground.py's tokenizer.
install(FILES text/bpe_tokenizer.py DESTINATION ${EP_TOOLS_INSTALL_DIR}/text COMPONENT tools)
set(EP_TOOL_WRAPPERS
    "embodied-convert-checkpoint=convert_checkpoint.py"
    "embodied-make-random-checkpoint=make_random_checkpoint.py"
    "embodied-reference-detect=reference/detect.py"
    "embodied-reference-occupancy=reference/occupancy.py"
    "embodied-reference-ground=reference/ground.py")
foreach(w ${EP_TOOL_WRAPPERS})
  string(REPLACE "=" ";" pair ${w})
  list(GET pair 0 EP_WRAPPER)
  list(GET pair 1 EP_WRAPPED)
  file(RELATIVE_PATH EP_WRAPPED_FROM_BINDIR ${CMAKE_INSTALL_FULL_BINDIR}
       ${CMAKE_INSTALL_PREFIX}/${EP_TOOLS_INSTALL_DIR}/${EP_WRAPPED})
  configure_file(wrapper.sh.in ${CMAKE_CURRENT_BINARY_DIR}/wrappers/${EP_WRAPPER} @ONLY)
  install(PROGRAMS ${CMAKE_CURRENT_BINARY_DIR}/wrappers/${EP_WRAPPER} DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tools)
endforeach()
