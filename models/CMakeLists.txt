# The model definitions the runtime and the tools read, and optionally the demo model: a seeded
# random tiny detection network (some 5 MB) so that an installed `embodied run` answers without
# --model. Generating it needs /usr/bin/python3 with torch, hence an option (tools/build_deb.sh
# turns it on).
option(EP_DEMO_MODEL "Generate and install the demo detection model" OFF)
set(EP_MODELS_INSTALL_DIR ${CMAKE_INSTALL_DATADIR}/embodied-perceptron/models)
file(GLOB EP_MODEL_DEFINITIONS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.json)
install(FILES ${EP_MODEL_DEFINITIONS} FORMAT.md README.md DESTINATION ${EP_MODELS_INSTALL_DIR} COMPONENT runtime)

if(EP_DEMO_MODEL)
  set(dir ${CMAKE_CURRENT_BINARY_DIR}/demo)
  set(tools ${CMAKE_SOURCE_DIR}/tools)
  add_custom_command(
    OUTPUT ${dir}/demo-detection.epm
    COMMAND ${CMAKE_COMMAND} -E make_directory ${dir}
    COMMAND /usr/bin/python3 ${tools}/make_random_checkpoint.py --kind detection --width tiny --seed 1
            --out ${dir}/demo-detection.pth
    COMMAND /usr/bin/python3 ${tools}/convert_checkpoint.py --kind detection --checkpoint ${dir}/demo-detection.pth
            --out ${dir}/demo-detection.epm
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/detection.json ${tools}/make_random_checkpoint.py
            ${tools}/convert_checkpoint.py ${tools}/model_defs.py ${tools}/model_file.py
    COMMENT "demo model (seeded random tiny detection network)"
    VERBATIM)
  add_custom_target(demo_model ALL DEPENDS ${dir}/demo-detection.epm)
  install(FILES ${dir}/demo-detection.epm DESTINATION ${EP_MODELS_INSTALL_DIR} COMPONENT runtime)
endif()
