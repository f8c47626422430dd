# The tokenizer's sources are compiled into each target so that libFuzzer sees their coverage.
find_package(nlohmann_json 3.2 REQUIRED)
file(GLOB EP_TEXT_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/runtime/text/*.cpp)
ep_fuzzer(fuzz_bpe_encode fuzz_bpe_encode.cpp ${EP_TEXT_SOURCES} LIBS ep_core nlohmann_json::nlohmann_json)
target_include_directories(fuzz_bpe_encode PRIVATE ${CMAKE_SOURCE_DIR}/tests/text ${CMAKE_BINARY_DIR}/layers/text)
target_compile_definitions(fuzz_bpe_encode PRIVATE EP_REPOSITORY_ROOT="${CMAKE_SOURCE_DIR}")
ep_fuzzer(fuzz_bpe_vocab fuzz_bpe_vocab.cpp ${EP_TEXT_SOURCES} LIBS ep_core nlohmann_json::nlohmann_json)
target_include_directories(fuzz_bpe_vocab PRIVATE ${CMAKE_SOURCE_DIR}/tests/text ${CMAKE_BINARY_DIR}/layers/text)
