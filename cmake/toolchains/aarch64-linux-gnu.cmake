# Cross-compiling for 64-bit Arm Debian (arm64) with Debian's cross compiler
# (g++-aarch64-linux-gnu) against an arm64 root that holds the target's libraries and headers
# (tools/cross_build_arm64.sh makes one; docs/packaging.md, "arm64"):
#
#   cmake -DCMAKE_TOOLCHAIN_FILE=cmake/toolchains/aarch64-linux-gnu.cmake -DEP_SYSROOT=DIR ...
#
# The C and C++ runtimes' headers and link libraries are the cross compiler's own
# (libc6-dev-arm64-cross, libstdc++-12-dev-arm64-cross: the same glibc and GCC releases as the
# root's); everything else comes from the root.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)

# try_compile projects read this file again: hand the root on to them.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES EP_SYSROOT)
if(NOT EP_SYSROOT)
  message(FATAL_ERROR "EP_SYSROOT: the arm64 root with the target's libraries (tools/cross_build_arm64.sh makes one)")
endif()
set(CMAKE_SYSROOT ${EP_SYSROOT})
set(CMAKE_FIND_ROOT_PATH ${EP_SYSROOT})
# pkg-config (libturbojpeg, libv4lconvert, ...) reads only the root's .pc files and prefixes
# their paths with the root.
set(ENV{PKG_CONFIG_SYSROOT_DIR} ${EP_SYSROOT})
set(ENV{PKG_CONFIG_LIBDIR} "${EP_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:${EP_SYSROOT}/usr/share/pkgconfig")
# Test discovery (gtest_discover_tests) and ctest run the arm64 binaries under user-mode qemu,
# which finds the loader and the libraries in the root.
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64-static -L ${EP_SYSROOT})

# Programs run on the build machine: the host's glslangValidator compiles the shaders and the
# host's python3 makes the demo model. Headers, libraries and CMake packages are the target's.
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
