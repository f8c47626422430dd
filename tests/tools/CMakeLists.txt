# Python tools of tools/: run with Debian's python3.
add_test(NAME tools_embodiedscan_to_manifest COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_embodiedscan_to_manifest.py)
