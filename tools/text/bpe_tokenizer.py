#!/usr/bin/python3
"""Reference implementation of RoBERTa's byte-level BPE tokenizer, standard library only.

It is written independently of runtime/text/ and follows the same rules, so the two can be
compared id for id:
  - GPT-2 pre-tokenisation, 's|'t|'re|'ve|'m|'ll|'d| ?\\p{L}+| ?\\p{N}+| ?[^\\s\\p{L}\\p{N}]+|\\s+(?!\\S)|\\s+,
    written out by hand with unicodedata categories (L*, N*) and the White_Space property;
  - each pre-token's UTF-8 bytes merged by GPT-2's loop (lowest-ranked pair first, all its
    occurrences left to right);
  - <s> and </s> around the pieces, at most 256 ids: the first 254 pieces are kept and
    `truncated` is set when more followed;
  - a pre-token longer than max_word_bytes is merged in chunks of that many bytes, cut at
    code point boundaries.

  bpe_tokenizer.py --vocab DIR "text" ...     prints the ids of each text
"""
import argparse
import json
import os
import sys
import unicodedata

MAX_IDS = 256
DEFAULT_MAX_WORD_BYTES = 16384

# The Unicode White_Space property (what \s matches in the pattern).
WHITE_SPACE = frozenset([0x09, 0x0A, 0x0B, 0x0C, 0x0D, 0x20, 0x85, 0xA0, 0x1680, 0x2028, 0x2029,
                         0x202F, 0x205F, 0x3000] + list(range(0x2000, 0x200B)))

LETTER, NUMBER, SPACE, OTHER = "L", "N", "S", "O"


def char_class(ch):
    if ord(ch) in WHITE_SPACE:
        return SPACE
    cat = unicodedata.category(ch)[0]
    if cat == "L":
        return LETTER
    if cat == "N":
        return NUMBER
    return OTHER


CONTRACTIONS = ("'s", "'t", "'re", "'ve", "'m", "'ll", "'d")


def pretokenize(text):
    """The pattern's matches, left to right."""
    out = []
    i, n = 0, len(text)
    classes = [char_class(c) for c in text]
    while i < n:
        hit = next((c for c in CONTRACTIONS if text.startswith(c, i)), None)
        if hit:
            out.append(hit)
            i += len(hit)
            continue
        start = i
        if text[i] == " " and i + 1 < n and classes[i + 1] != SPACE:
            i += 1
        if classes[i] != SPACE:
            cls = classes[i]
            while i < n and classes[i] == cls:
                i += 1
            out.append(text[start:i])
            continue
        # whitespace: the run, less its last character when a non-space follows it
        j = i
        while j < n and classes[j] == SPACE:
            j += 1
        if j < n and j - i >= 2:
            j -= 1
        out.append(text[i:j])
        i = j
    return out


def bytes_to_unicode():
    """GPT-2's byte -> printable character map."""
    keep = (list(range(ord("!"), ord("~") + 1)) + list(range(0xA1, 0xAD)) + list(range(0xAE, 0x100)))
    table, extra = {}, 0
    for b in range(256):
        if b in keep:
            table[b] = chr(b)
        else:
            table[b] = chr(256 + extra)
            extra += 1
    return table


class BpeTokenizer:
    def __init__(self, vocab_json, merges_txt, max_word_bytes=DEFAULT_MAX_WORD_BYTES):
        decode = {c: b for b, c in bytes_to_unicode().items()}

        def to_bytes(s):
            return bytes(decode[c] for c in s) if all(c in decode for c in s) else None

        vocab = json.loads(vocab_json)
        self.bos, self.eos, self.unk = vocab["<s>"], vocab["</s>"], vocab["<unk>"]
        self.ids = {}
        for key, value in vocab.items():
            b = to_bytes(key)
            if b is not None:
                self.ids[b] = value
        self.ranks = {}
        lines = merges_txt.split("\n")
        for number, line in enumerate(lines):
            line = line.rstrip("\r")
            if not line or (number == 0 and line.startswith("#version")):
                continue
            left, right = line.split(" ")
            self.ranks[(to_bytes(left), to_bytes(right))] = len(self.ranks)
        self.max_word_bytes = max_word_bytes

    def bpe(self, word):
        """GPT-2's merge loop over the bytes of one pre-token."""
        parts = [word[i:i + 1] for i in range(len(word))]
        while len(parts) > 1:
            pairs = set(zip(parts, parts[1:]))
            best = min(pairs, key=lambda p: self.ranks.get(p, float("inf")))
            if best not in self.ranks:
                break
            merged, i = [], 0
            while i < len(parts):
                if i + 1 < len(parts) and parts[i] == best[0] and parts[i + 1] == best[1]:
                    merged.append(parts[i] + parts[i + 1])
                    i += 2
                else:
                    merged.append(parts[i])
                    i += 1
            parts = merged
        return parts

    def chunks(self, word):
        while word:
            take = len(word)
            if take > self.max_word_bytes:
                take = self.max_word_bytes
                while word[take] & 0xC0 == 0x80:
                    take -= 1
            yield word[:take]
            word = word[take:]

    def encode(self, text):
        """(ids, truncated) for a str."""
        pieces = []
        limit = MAX_IDS - 2
        for token in pretokenize(text):
            for chunk in self.chunks(token.encode("utf-8")):
                for piece in self.bpe(chunk):
                    if len(pieces) == limit:
                        return [self.bos] + pieces + [self.eos], True
                    pieces.append(self.ids.get(piece, self.unk))
        return [self.bos] + pieces + [self.eos], False


def load(directory, max_word_bytes=DEFAULT_MAX_WORD_BYTES):
    with open(os.path.join(directory, "vocab.json"), encoding="utf-8") as f:
        vocab = f.read()
    with open(os.path.join(directory, "merges.txt"), encoding="utf-8") as f:
        merges = f.read()
    return BpeTokenizer(vocab, merges, max_word_bytes)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--vocab", required=True, help="folder with vocab.json and merges.txt")
    parser.add_argument("text", nargs="+")
    args = parser.parse_args()
    tok = load(args.vocab)
    for t in args.text:
        ids, truncated = tok.encode(t)
        print(" ".join(map(str, ids)) + (" (truncated)" if truncated else ""))


if __name__ == "__main__":
    main()
