// GPT-2's reversible byte-to-unicode alphabet: vocab.json and merges.txt spell every byte as
// one printable code point (printable Latin-1 bytes stand for themselves, the other 68 bytes
// map to U+0100.. in byte order), so that "Ġ" (U+0120) is the space byte 0x20.
#pragma once

#include <cstdint>

namespace ep::text {

char32_t byte_to_unicode(uint8_t byte);

// The byte a code point of the alphabet stands for, or -1 for a code point outside it.
int unicode_to_byte(char32_t cp);

}  // namespace ep::text
