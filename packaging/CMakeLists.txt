# What a robot installs: the service, its example configuration, and the Debian packages
# (CPack's DEB generator; tools/build_deb.sh builds them, docs/packaging.md describes them).
#
#   embodied-perceptron            component runtime: the binary (SPIR-V inside), the model
#                                  definitions, the demo model, the unit, the config (a conffile)
#   embodied-perceptron-openni2    component openni2: the OpenNI2 camera driver module
#   embodied-perceptron-libcamera  component libcamera: the libcamera camera driver module
#   embodied-perceptron-tools      component tools: the converter, the checkpoint generator and
#                                  the PyTorch reference, with wrappers in bin/
set(EP_CONFIG_INSTALL_DIR ${CMAKE_INSTALL_FULL_SYSCONFDIR}/embodied-perceptron)
set(EP_CONFIG_FILE ${EP_CONFIG_INSTALL_DIR}/embodied.conf)
set(EP_BINARY ${CMAKE_INSTALL_FULL_BINDIR}/embodied)
# Debian's place: /usr/share/doc/<package>.
set(EP_DOC_SUBDIR ${CMAKE_INSTALL_DATADIR}/doc/embodied-perceptron)
set(EP_DOC_DIR ${CMAKE_INSTALL_PREFIX}/${EP_DOC_SUBDIR})
configure_file(embodied-perceptron.service.in embodied-perceptron.service @ONLY)
# Under the prefix: /usr/lib/systemd/system, which systemd reads beside /lib/systemd/system.
set(EP_UNIT_INSTALL_DIR lib/systemd/system)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/embodied-perceptron.service DESTINATION ${EP_UNIT_INSTALL_DIR}
        COMPONENT runtime)
# /etc itself only for the /usr prefix (GNUInstallDirs' rule); under any other prefix the config
# follows `cmake --install --prefix` like every other file.
file(RELATIVE_PATH config_under_prefix ${CMAKE_INSTALL_PREFIX} ${EP_CONFIG_INSTALL_DIR})
if(config_under_prefix MATCHES "^\\.\\./")
  set(config_destination ${EP_CONFIG_INSTALL_DIR})
else()
  set(config_destination ${config_under_prefix})
endif()
install(FILES embodied.conf DESTINATION ${config_destination} COMPONENT runtime)
install(FILES ${CMAKE_SOURCE_DIR}/docs/packaging.md ${CMAKE_SOURCE_DIR}/docs/config-file.md
        DESTINATION ${EP_DOC_SUBDIR} COMPONENT runtime)
# For the install test: where each piece lands, relative to the install prefix or absolute.
set(EP_CONFIG_INSTALL_DIR ${EP_CONFIG_INSTALL_DIR} PARENT_SCOPE)
set(EP_UNIT_INSTALL_DIR ${EP_UNIT_INSTALL_DIR} PARENT_SCOPE)

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME embodied-perceptron)
set(CPACK_PACKAGE_VENDOR "embodied-perceptron")
set(CPACK_PACKAGE_CONTACT "embodied-perceptron maintainers <embodied-perceptron@localhost>")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
# No CPACK_PACKAGE_DESCRIPTION_SUMMARY: CPack would put it above every package's own summary.
set(CPACK_PACKAGING_INSTALL_PREFIX ${CMAKE_INSTALL_PREFIX})
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_ENABLE_COMPONENT_DEPENDS ON)

set(CPACK_COMPONENTS_ALL runtime tools)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME embodied-perceptron)
set(CPACK_DEBIAN_RUNTIME_DESCRIPTION "3D perception on Vulkan compute: the embodied binary and service
Detection, grounding and occupancy from RGB-D cameras, recordings or a synthetic room,
on any Vulkan 1.1 device (lavapipe included). Runs as embodied-perceptron.service.")
# Files under /etc are the administrator's: dpkg keeps their edits on upgrade.
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/runtime/conffiles "${EP_CONFIG_FILE}\n")
set(CPACK_DEBIAN_RUNTIME_PACKAGE_CONTROL_EXTRA ${CMAKE_CURRENT_BINARY_DIR}/runtime/conffiles)
# A Vulkan driver is needed at run time, whichever the robot has (mesa-vulkan-drivers: lavapipe).
set(CPACK_DEBIAN_RUNTIME_PACKAGE_RECOMMENDS "mesa-vulkan-drivers | vulkan-icd")
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SUGGESTS
    "embodied-perceptron-openni2, embodied-perceptron-libcamera, embodied-perceptron-tools")

# One package per camera driver module, so that the main package pulls neither OpenNI2 nor
# libcamera.
foreach(driver openni2 libcamera)
  if(TARGET ep_camera_${driver})
    string(TOUPPER ${driver} up)
    list(APPEND CPACK_COMPONENTS_ALL ${driver})
    set(CPACK_DEBIAN_${up}_PACKAGE_NAME embodied-perceptron-${driver})
    set(CPACK_COMPONENT_${up}_DEPENDS runtime)
    set(CPACK_DEBIAN_${up}_DESCRIPTION "embodied-perceptron camera driver for ${driver}
The module embodied loads when a '${driver}:' source is opened.")
  endif()
endforeach()

set(CPACK_DEBIAN_TOOLS_PACKAGE_NAME embodied-perceptron-tools)
set(CPACK_DEBIAN_TOOLS_PACKAGE_ARCHITECTURE all)
# The scripts read the model definitions of the main package (share/embodied-perceptron/models).
set(CPACK_COMPONENT_TOOLS_DEPENDS runtime)
set(CPACK_DEBIAN_TOOLS_PACKAGE_DEPENDS "python3, python3-torch, python3-numpy, python3-opencv")
set(CPACK_DEBIAN_TOOLS_PACKAGE_SHLIBDEPS OFF)
set(CPACK_DEBIAN_TOOLS_DESCRIPTION "embodied-perceptron model tools: checkpoint converter and PyTorch reference
embodied-convert-checkpoint turns an official checkpoint into a model file;
embodied-make-random-checkpoint writes seeded random ones; embodied-reference-*
run the PyTorch reference the runtime is checked against.")

include(CPack)
