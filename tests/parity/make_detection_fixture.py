#!/usr/bin/env python3
"""Writes the detection parity fixture: a seeded tiny random checkpoint in the official layout,
its model file, and the PyTorch reference's dumps on a few real views.

    make_detection_fixture.py --out DIR [--views N] [--every K] [--mode multiview|continuous]

Exits 77 (a CTest skip) when ../shared/data is absent.
"""
import argparse
import os
import sys

from fixture_common import DATA, SKIP, run, tiny_model, tool


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--views", type=int, default=3)
    ap.add_argument("--every", type=int, default=20)
    ap.add_argument("--mode", default="multiview")
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    data = os.path.join(DATA, "7scenes-redkitchen")
    if not os.path.isdir(data):
        print("no ../shared/data/7scenes-redkitchen: skipping", file=sys.stderr)
        return SKIP
    py = sys.executable
    ckpt, _ = tiny_model("detection", args.seed, args.out, "tiny")
    run([py, tool("reference", "detect.py"), "--checkpoint", ckpt, "--source", "frames:" + data,
         "--mode", args.mode, "--every", str(args.every), "--max-frames", str(args.views),
         "--dump", os.path.join(args.out, "dump"), "--out", os.path.join(args.out, "reference.jsonl")])
    # Continuous mode with a 2-view window over 5 frames: three evictions, so the runtime's
    # incremental volume is checked against the batch computation over each window.
    run([py, tool("reference", "detect.py"), "--checkpoint", ckpt, "--source", "frames:" + data,
         "--mode", "continuous", "--every", "10", "--max-frames", "5", "--window", "2",
         "--dump", os.path.join(args.out, "dump_continuous"), "--out", os.path.join(args.out, "reference_continuous.jsonl")])
    return 0


if __name__ == "__main__":
    sys.exit(main())
