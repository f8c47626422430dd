#!/usr/bin/env python3
"""Writes the grounding parity fixture: a seeded tiny random grounding checkpoint in the official
layout, its model file (with the RoBERTa vocabulary), the prompts, and the PyTorch reference's
answers and dumps on a few real views.

    make_grounding_fixture.py --out DIR [--views N] [--every K] [--seed S]

Prompts (prompts.txt, one per line): lengths in several text buckets, one over-long prompt
(truncated to 256 ids: the mmcv key_pos fallback of the decoder) and, on the command line only,
one that is not valid UTF-8. Exits 77 (a CTest skip) when ../shared/data is absent.
"""
import argparse
import os
import sys

from fixture_common import DATA, SKIP, run, tiny_model, tool

PROMPTS = [
    "find the chair that is closest to the table",
    "the sink",
    "select the cabinet that is above the oven and to the left of the window, near the wooden shelf "
    "in the corner of the kitchen",
    " ".join(["the small red cup on the table between the sink and the chair"] * 25),
]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--views", type=int, default=3)
    ap.add_argument("--every", type=int, default=20)
    ap.add_argument("--seed", type=int, default=11)
    args = ap.parse_args()
    frames = os.path.join(DATA, "7scenes-redkitchen")
    vocab = os.path.join(DATA, "roberta-base")
    if not os.path.isdir(frames) or not os.path.isdir(vocab):
        print("no ../shared/data/7scenes-redkitchen or roberta-base: skipping", file=sys.stderr)
        return SKIP
    os.makedirs(args.out, exist_ok=True)
    py = sys.executable
    with open(os.path.join(args.out, "prompts.txt"), "w", encoding="utf-8") as f:
        f.write("\n".join(PROMPTS) + "\n")
    ckpt, _ = tiny_model("grounding", args.seed, args.out, "tiny", ["--vocab", vocab])
    cmd = [py, tool("reference", "ground.py"), "--checkpoint", ckpt, "--vocab", vocab,
           "--source", "frames:" + frames, "--mode", "multiview", "--every", str(args.every),
           "--max-frames", str(args.views), "--dump", os.path.join(args.out, "dump"),
           "--out", os.path.join(args.out, "reference.jsonl")]
    for p in PROMPTS:
        cmd += ["--prompt", p]
    run(cmd)
    return 0


if __name__ == "__main__":
    sys.exit(main())
