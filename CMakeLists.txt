cmake_minimum_required(VERSION 3.22)
project(embodied_perceptron VERSION 0.1.0 LANGUAGES C CXX)

# One project for the runtime, its shaders, drivers, tools and tests.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(EP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(EP_BUILD_BENCH "Build the benchmarks" ON)
option(EP_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(EP_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
# On: the binaries also look in this build and source tree (camera driver modules, the scripts
# `embodied bench` runs). Off for packages (tools/build_deb.sh): only the installed paths.
option(EP_BUILD_TREE_PATHS "Look for modules and scripts in the build and source trees" ON)

if(EP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(Vulkan REQUIRED)
find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
find_package(OpenCVParts REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

include(cmake/Layers.cmake)
include(cmake/Shaders.cmake)

enable_testing()
add_subdirectory(shaders)
add_subdirectory(runtime)
add_subdirectory(drivers)
add_subdirectory(tools)
add_subdirectory(models)
if(EP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
# The service, its config and the Debian packages of all the install rules above.
add_subdirectory(packaging)
if(EP_BUILD_TESTS)
  add_subdirectory(tests)
endif()
