# libFuzzer targets for the parsers of untrusted bytes; built with -DEP_BUILD_FUZZ=ON and clang.
# Each parser declares its target in its own tests/fuzz/<name>.cmake with
#   ep_fuzzer(<target> <sources...> LIBS <libraries...>)
# and tools/run_fuzzers.sh runs them for a bounded time.
if(NOT EP_BUILD_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "EP_BUILD_FUZZ needs clang (cmake -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang)")
endif()

function(ep_fuzzer name)
  cmake_parse_arguments(F "" "" "LIBS" ${ARGN})
  add_executable(${name} ${F_UNPARSED_ARGUMENTS})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE ${F_LIBS})
endfunction()

file(GLOB EP_FUZZ_LISTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
list(SORT EP_FUZZ_LISTS)
foreach(f ${EP_FUZZ_LISTS})
  include(${f})
endforeach()
