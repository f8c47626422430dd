#!/usr/bin/env python3
"""Writes the occupancy parity fixture: a seeded tiny random checkpoint in the official layout,
its model file, and the PyTorch reference's dumps on real views (multi-view: 3 views;
continuous: 5 views with a 2-view image window, so the incremental volume wraps around).

    make_occupancy_fixture.py --out DIR

Exits 77 (a CTest skip) when ../shared/data is absent.
"""
import argparse
import os
import sys

from fixture_common import DATA, SKIP, run, tiny_model, tool


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    data = os.path.join(DATA, "7scenes-redkitchen")
    if not os.path.isdir(data):
        print("no ../shared/data/7scenes-redkitchen: skipping", file=sys.stderr)
        return SKIP
    py = sys.executable
    ckpt, _ = tiny_model("occupancy", args.seed, args.out, "tiny_occ")
    ref = tool("reference", "occupancy.py")
    run([py, ref, "--checkpoint", ckpt, "--source", "frames:" + data, "--mode", "multiview", "--every", "20",
         "--max-frames", "3", "--dump", os.path.join(args.out, "dump"), "--out", os.path.join(args.out, "reference.jsonl")])
    run([py, ref, "--checkpoint", ckpt, "--source", "frames:" + data, "--mode", "continuous", "--every", "10",
         "--max-frames", "5", "--window", "2", "--dump", os.path.join(args.out, "dump_continuous"),
         "--out", os.path.join(args.out, "reference_continuous.jsonl")])
    return 0


if __name__ == "__main__":
    sys.exit(main())
