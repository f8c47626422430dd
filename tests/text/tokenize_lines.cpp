// Reads prompts as hex-encoded bytes, one a line, and writes one answer a line:
//   ok <truncated 0|1> <id> <id> ...     or     error <message>
// Used by tools/text/check_tokenizer_parity.py to compare with the Python reference.
#include <cstdio>
#include <iostream>
#include <string>

#include "embodied/text/bpe_tokenizer.h"

namespace {

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s VOCAB_DIR < hex-lines\n", argv[0]);
    return 2;
  }
  auto tok = ep::text::BpeTokenizer::from_directory(argv[1]);
  if (!tok) {
    std::fprintf(stderr, "%s\n", tok.status().message());
    return 1;
  }
  ep::text::TokenIds ids;
  std::string line, bytes;
  while (std::getline(std::cin, line)) {
    bytes.clear();
    if (line.size() % 2 != 0) {
      std::printf("error odd hex line\n");
      continue;
    }
    bool bad = false;
    for (size_t i = 0; i < line.size(); i += 2) {
      const int hi = hex_value(line[i]), lo = hex_value(line[i + 1]);
      if (hi < 0 || lo < 0) bad = true;
      bytes.push_back(static_cast<char>(hi * 16 + lo));
    }
    if (bad) {
      std::printf("error bad hex\n");
      continue;
    }
    ep::Status st = tok->encode(bytes, &ids);
    if (!st.is_ok()) {
      std::printf("error %s\n", st.message());
      continue;
    }
    std::printf("ok %d", ids.truncated ? 1 : 0);
    for (int32_t id : ids.view()) std::printf(" %d", id);
    std::printf("\n");
  }
  return 0;
}
