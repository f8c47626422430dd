#!/usr/bin/python3
"""Compares the C++ tokenizer (through tests/text/tokenize_lines.cpp) with the Python reference
bpe_tokenizer.py on the prompt corpus, id for id, truncation flag included; invalid UTF-8 must be
an error in C++. When the `regex` module (the one the GPT-2 pattern was written for) is
installed, the hand-written pre-tokeniser is also checked against the pattern itself, on the
corpus and on every assigned code point. Exit 0 on agreement, 1 on a difference, 77 when the
vocabulary folder is absent.

  check_tokenizer_parity.py --tool PATH/ep_tokenize_lines --vocab DIR
"""
import argparse
import os
import subprocess
import sys
import time
import unicodedata

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import bpe_tokenizer  # noqa: E402
import prompt_corpus  # noqa: E402

PATTERN = r"""'s|'t|'re|'ve|'m|'ll|'d| ?\p{L}+| ?\p{N}+| ?[^\s\p{L}\p{N}]+|\s+(?!\S)|\s+"""


def code_point_sweep(group=24):
    """Strings that put every assigned code point next to letters, digits, spaces and
    punctuation; short enough that none is truncated, so every code point is compared."""
    cps = [cp for cp in range(0x110000)
           if unicodedata.category(chr(cp)) not in ("Cn", "Co", "Cs")]
    seps = ["", " ", "a", "1", "  ", "'", "\n"]
    out = []
    for start in range(0, len(cps), group):
        chunk = cps[start:start + group]
        out.append("".join(chr(cp) + seps[k % len(seps)] for k, cp in enumerate(chunk)))
    return out


def check_pretokenizer(texts, sweep):
    try:
        import regex
    except ImportError:
        print("pre-tokeniser vs regex: skipped (python3-regex not installed)")
        return 0
    pat = regex.compile(PATTERN)
    bad = 0
    for t in texts + sweep:
        want = pat.findall(t)
        got = bpe_tokenizer.pretokenize(t)
        if want != got:
            bad += 1
            if bad <= 5:
                print(f"pre-tokeniser differs from the pattern on {t!r}:\n  pattern {want}\n  hand    {got}")
    print(f"pre-tokeniser vs regex {regex.__version__}: {len(texts)} prompts and {len(sweep)} code point "
          f"strings, {bad} differ")
    return bad


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tool", required=True)
    ap.add_argument("--vocab", required=True)
    args = ap.parse_args()
    if not (os.path.isfile(os.path.join(args.vocab, "vocab.json")) and
            os.path.isfile(os.path.join(args.vocab, "merges.txt"))):
        print(f"no vocab.json and merges.txt in {args.vocab}: skipped")
        return 77

    corpus = prompt_corpus.corpus()
    sweep = code_point_sweep()
    cases = corpus + [(t.encode("utf-8"), t) for t in sweep]
    t0 = time.time()
    ref = bpe_tokenizer.load(args.vocab)
    expected = [None if text is None else ref.encode(text) for _, text in cases]
    t1 = time.time()
    stdin = "".join(raw.hex() + "\n" for raw, _ in cases)
    run = subprocess.run([args.tool, args.vocab], input=stdin, capture_output=True, text=True, check=False)
    t2 = time.time()
    if run.returncode != 0:
        print(f"{args.tool} failed ({run.returncode}): {run.stderr}")
        return 1
    answers = run.stdout.splitlines()
    if len(answers) != len(cases):
        print(f"expected {len(cases)} answers, got {len(answers)}")
        return 1

    mismatches = 0
    truncated = 0
    for (raw, text), want, got in zip(cases, expected, answers):
        if want is None:
            if not got.startswith("error "):
                mismatches += 1
                print(f"invalid UTF-8 {raw!r} was accepted: {got}")
            continue
        ids, trunc = want
        truncated += trunc
        line = "ok %d %s" % (1 if trunc else 0, " ".join(map(str, ids)))
        if got != line:
            mismatches += 1
            if mismatches <= 5:
                print(f"differs on {text[:80]!r} ({len(raw)} bytes):\n  python {line[:300]}\n  c++    {got[:300]}")
    print(f"tokenizer parity: {len(corpus)} prompts ({truncated} truncated, "
          f"{sum(1 for w in expected if w is None)} invalid UTF-8) and {len(sweep)} strings covering every "
          f"assigned code point, {mismatches} differ; python {t1 - t0:.1f}s, c++ {t2 - t1:.2f}s")
    bad = check_pretokenizer([t for _, t in corpus if t is not None], sweep)
    return 1 if mismatches or bad else 0


if __name__ == "__main__":
    sys.exit(main())
