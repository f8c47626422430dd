#!/usr/bin/env python3
"""Test fixture: seeded tiny random checkpoints converted into model files.

  make_tiny_models.py OUT_DIR

Writes OUT_DIR/<kind>.pth, OUT_DIR/<kind>.epm (fp32; grounding also as fp16 in
grounding-fp16.epm) and OUT_DIR/<kind>.tensors/ (the converter's tensors as .npy) for the C++
tests and the round-trip check.
"""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "tools"))
import convert_checkpoint as cc  # noqa: E402
import make_random_checkpoint as mrc  # noqa: E402
import model_defs as md  # noqa: E402
import torch  # noqa: E402

VOCAB = os.path.join(HERE, "..", "..", "..", "shared", "data", "roberta-base")


def make_vocab_dir(out_dir: str) -> str:
    """The real RoBERTa files when present, else a small stand-in with the right entry count."""
    if os.path.isfile(os.path.join(VOCAB, "vocab.json")):
        return VOCAB
    d = os.path.join(out_dir, "vocab")
    os.makedirs(d, exist_ok=True)
    import json
    with open(os.path.join(d, "vocab.json"), "w") as f:
        json.dump({f"tok{i}": i for i in range(50265)}, f)
    with open(os.path.join(d, "merges.txt"), "w") as f:
        f.write("#version: 0.2\nt o\n")
    return d


def main() -> int:
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    torch.set_num_threads(1)
    vocab = make_vocab_dir(out)
    for seed, kind in enumerate(md.KINDS, start=11):
        h = md.variant_hyper(kind, "tiny")
        sd = mrc.random_state_dict(kind, h, seed)
        torch.save({"meta": {"seed": seed}, "state_dict": sd, "optimizer": {"state": {}}},
                   os.path.join(out, f"{kind}.pth"))
        v = vocab if kind == "grounding" else None
        cc.convert(kind, sd, os.path.join(out, f"{kind}.epm"), "fp32", None, v, os.path.join(out, f"{kind}.tensors"))
        if kind == "grounding":
            cc.convert(kind, sd, os.path.join(out, "grounding-fp16.epm"), "fp16", None, v, None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
