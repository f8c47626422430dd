# What a robot installs: the service, its example configuration, and the Debian packages
# (CPack's DEB generator; tools/build_deb.sh builds them, docs/packaging.md describes them).
#
#   embodied-perceptron            component runtime: the binary (SPIR-V inside), the model
#                                  definitions, the demo model, the unit, the config (a conffile)
#   embodied-perceptron-openni2    component openni2: the OpenNI2 camera driver module
#   embodied-perceptron-libcamera  component libcamera: the libcamera camera driver module
#   embodied-perceptron-tools      component tools: the converter, the checkpoint generator and
#                                  the PyTorch reference, with wrappers in bin/
#   libembodied-perceptron-dev     component dev: the embeddable library (one static archive), its
#                                  public headers, a CMake package config and a pkg-config file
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

# The embeddable library (runtime/CMakeLists.txt, docs/library.md): the archive, the two public
# headers, find_package(EmbodiedPerceptron) and embodied-perceptron.pc, both relocatable (they
# find the prefix from where they lie).
include(CMakePackageConfigHelpers)
set(EP_CMAKE_PACKAGE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/EmbodiedPerceptron)
install(TARGETS embodied_perceptron EXPORT EmbodiedPerceptronTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
install(FILES ${CMAKE_SOURCE_DIR}/runtime/api/perceptron.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/embodied/api
        COMPONENT dev)
install(FILES ${CMAKE_SOURCE_DIR}/runtime/core/status.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/embodied/core
        COMPONENT dev)
install(EXPORT EmbodiedPerceptronTargets NAMESPACE EmbodiedPerceptron:: DESTINATION ${EP_CMAKE_PACKAGE_DIR}
        COMPONENT dev)
configure_package_config_file(EmbodiedPerceptronConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/EmbodiedPerceptronConfig.cmake
                              INSTALL_DESTINATION ${EP_CMAKE_PACKAGE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/EmbodiedPerceptronConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/EmbodiedPerceptronConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/EmbodiedPerceptronConfigVersion.cmake
        DESTINATION ${EP_CMAKE_PACKAGE_DIR} COMPONENT dev)
set(EP_PKGCONFIG_DIR ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
file(RELATIVE_PATH EP_PC_PREFIX_FROM_PCDIR /prefix/${EP_PKGCONFIG_DIR} /prefix)
string(REGEX REPLACE "/$" "" EP_PC_PREFIX_FROM_PCDIR "${EP_PC_PREFIX_FROM_PCDIR}")
list(TRANSFORM EP_LIBRARY_SYSTEM_LIBS PREPEND -l OUTPUT_VARIABLE EP_PC_SYSTEM_LIBS)
list(APPEND EP_PC_SYSTEM_LIBS ${EP_LIBRARY_LINK_OPTIONS})
string(REPLACE ";" " " EP_PC_SYSTEM_LIBS "${EP_PC_SYSTEM_LIBS}")
configure_file(embodied-perceptron.pc.in ${CMAKE_CURRENT_BINARY_DIR}/embodied-perceptron.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/embodied-perceptron.pc DESTINATION ${EP_PKGCONFIG_DIR} COMPONENT dev)
install(FILES ${CMAKE_SOURCE_DIR}/docs/library.md DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/libembodied-perceptron-dev
        COMPONENT dev)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/examples/ DESTINATION ${CMAKE_INSTALL_DATADIR}/doc/libembodied-perceptron-dev/examples
        COMPONENT dev)
# For the install test.
set(EP_CMAKE_PACKAGE_DIR ${EP_CMAKE_PACKAGE_DIR} PARENT_SCOPE)
set(EP_PKGCONFIG_DIR ${EP_PKGCONFIG_DIR} PARENT_SCOPE)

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
# A cross build (cmake/toolchains/) packages for the target's Debian architecture, and
# dpkg-shlibdeps reads the target root's libraries with the target's objdump. The root's
# packages are not in dpkg's database: their symbols and shlibs files are gathered in
# <root>/DEBIAN (tools/cross_build_arm64.sh), where dpkg-shlibdeps looks for the libraries it
# finds in no installed package.
if(CMAKE_CROSSCOMPILING)
  execute_process(COMMAND dpkg-architecture -t${CMAKE_LIBRARY_ARCHITECTURE} -qDEB_HOST_ARCH
                  OUTPUT_VARIABLE EP_DEB_ARCHITECTURE OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${EP_DEB_ARCHITECTURE})
  set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS_PRIVATE_DIRS
      ${CMAKE_SYSROOT}/lib/${CMAKE_LIBRARY_ARCHITECTURE} ${CMAKE_SYSROOT}/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE})
  file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/cpack_cross.cmake "set(ENV{DEB_HOST_ARCH} ${EP_DEB_ARCHITECTURE})\n")
  set(CPACK_PROJECT_CONFIG_FILE ${CMAKE_CURRENT_BINARY_DIR}/cpack_cross.cmake)
endif()

set(CPACK_COMPONENTS_ALL runtime tools dev)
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

# The static archive needs, to link, the -dev packages of the libraries it calls.
set(CPACK_DEBIAN_DEV_PACKAGE_NAME libembodied-perceptron-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_DEBIAN_DEV_PACKAGE_DEPENDS
    "libvulkan-dev, libopencv-core-dev, libopencv-imgproc-dev, libturbojpeg0-dev, libpng-dev, zlib1g-dev")
# The demo model and the model definitions; a robot brings its own converted model.
set(CPACK_DEBIAN_DEV_PACKAGE_SUGGESTS "embodied-perceptron, embodied-perceptron-tools")
set(CPACK_DEBIAN_DEV_DESCRIPTION "embodied-perceptron embeddable library: headers and static library
Continuous 3D detection inside a robot's own process (embodied/api/perceptron.h):
open a model, push RGB-D frames with their poses, read 9-DoF boxes. Everything
is allocated at start-up; errors are values. find_package(EmbodiedPerceptron)
gives EmbodiedPerceptron::embodied; pkg-config embodied-perceptron.")

include(CPack)
