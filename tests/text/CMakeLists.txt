ep_test(test_text
  test_utf8.cpp
  test_unicode_class.cpp
  test_pretokenizer.cpp
  test_vocab_parsers.cpp
  test_bpe_tokenizer.cpp
  test_bpe_roberta.cpp)
# The ENVIRONMENT that ep_test passes reaches the tests with its first variable only (the
# GoogleTest module splits the list), so the repository root also comes in at compile time.
target_compile_definitions(test_text PRIVATE EP_REPOSITORY_ROOT="${CMAKE_SOURCE_DIR}")

# Line-oriented front end for the parity check against tools/text/bpe_tokenizer.py.
add_executable(ep_tokenize_lines tokenize_lines.cpp)
target_link_libraries(ep_tokenize_lines PRIVATE ep_runtime)

set(EP_ROBERTA_DIR ${CMAKE_SOURCE_DIR}/../shared/data/roberta-base)
add_test(NAME text_tokenizer_parity_with_python
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/text/check_tokenizer_parity.py
          --tool $<TARGET_FILE:ep_tokenize_lines> --vocab ${EP_ROBERTA_DIR})
set_tests_properties(text_tokenizer_parity_with_python PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)

add_test(NAME text_unicode_table_is_current
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/text/gen_unicode_table.py --check)
set_tests_properties(text_unicode_table_is_current PROPERTIES SKIP_RETURN_CODE 77)
