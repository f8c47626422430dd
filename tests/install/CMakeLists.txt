# The install rules the Debian packages are made of (packaging/CMakeLists.txt): each component
# installed alone into a scratch DESTDIR holds what its package must, and the installed binary
# runs from there with its config file and, without --model, the demo model beside it.
set(EP_INSTALL_DRIVERS "")
foreach(driver openni2 libcamera)
  if(TARGET ep_camera_${driver})
    list(APPEND EP_INSTALL_DRIVERS ${driver})
  endif()
endforeach()
string(REPLACE ";" "," EP_INSTALL_DRIVERS "${EP_INSTALL_DRIVERS}")
add_test(NAME install_tree
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_install.py
                 --cmake ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --scratch ${CMAKE_CURRENT_BINARY_DIR}/destdir
                 --prefix ${CMAKE_INSTALL_PREFIX} --bindir ${CMAKE_INSTALL_BINDIR}
                 --datadir ${CMAKE_INSTALL_DATADIR} --plugin-dir ${EP_PLUGIN_INSTALL_SUBDIR}
                 --unit-dir ${EP_UNIT_INSTALL_DIR} --config-dir ${EP_CONFIG_INSTALL_DIR}
                 "--drivers=${EP_INSTALL_DRIVERS}"
                 # the cli_tiny_model fixture's model stands in for the demo model
                 --demo-model ${CMAKE_BINARY_DIR}/tests/cli/tiny_model/tiny-detection.epm)
# Both tests install component runtime from the same build tree, which writes its install
# manifest there: one at a time.
set_tests_properties(install_tree PROPERTIES FIXTURES_REQUIRED tiny_model TIMEOUT 300
                     ENVIRONMENT "EP_VK_DEVICE=llvmpipe" RESOURCE_LOCK ep_install_manifest)

# The embeddable library as a robot's project gets it (component dev, docs/library.md):
# examples/ built against the installed runtime and dev components alone, with CMake and with
# pkg-config, each run on its 3 frames.
add_test(NAME install_example
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_example.py
                 --cmake ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --scratch ${CMAKE_CURRENT_BINARY_DIR}/example
                 --prefix ${CMAKE_INSTALL_PREFIX} --libdir ${CMAKE_INSTALL_LIBDIR}
                 --includedir ${CMAKE_INSTALL_INCLUDEDIR} --cmake-package-dir ${EP_CMAKE_PACKAGE_DIR}
                 --pkgconfig-dir ${EP_PKGCONFIG_DIR} --examples ${CMAKE_SOURCE_DIR}/examples
                 --model ${CMAKE_BINARY_DIR}/tests/cli/tiny_model/tiny-detection.epm
                 --generator ${CMAKE_GENERATOR} --cxx ${CMAKE_CXX_COMPILER})
set_tests_properties(install_example PROPERTIES FIXTURES_REQUIRED tiny_model TIMEOUT 300
                     ENVIRONMENT "EP_VK_DEVICE=llvmpipe" RESOURCE_LOCK ep_install_manifest)
