#!/usr/bin/env python3
"""Writes the occupancy parity fixture: a seeded tiny random checkpoint in the official layout,
its model file, and the PyTorch reference's dumps on real views (multi-view: 3 views;
continuous: 5 views with a 2-view image window, so the incremental volume wraps around).

    make_occupancy_fixture.py --out DIR

Exits 77 (a CTest skip) when ../shared/data is absent.
"""
import argparse
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def run(cmd):
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    data = os.path.join(os.path.dirname(ROOT), "shared", "data", "7scenes-redkitchen")
    if not os.path.isdir(data):
        print("no ../shared/data/7scenes-redkitchen: skipping", file=sys.stderr)
        return 77
    os.makedirs(args.out, exist_ok=True)
    py = sys.executable
    ckpt = os.path.join(args.out, "tiny_occ.pth")
    model = os.path.join(args.out, "tiny_occ.epm")
    run([py, os.path.join(ROOT, "tools", "make_random_checkpoint.py"), "--kind", "occupancy", "--width", "tiny",
         "--seed", str(args.seed), "--out", ckpt])
    run([py, os.path.join(ROOT, "tools", "convert_checkpoint.py"), "--kind", "occupancy", "--checkpoint", ckpt,
         "--out", model])
    ref = os.path.join(ROOT, "tools", "reference", "occupancy.py")
    run([py, ref, "--checkpoint", ckpt, "--source", "frames:" + data, "--mode", "multiview", "--every", "20",
         "--max-frames", "3", "--dump", os.path.join(args.out, "dump"), "--out", os.path.join(args.out, "reference.jsonl")])
    run([py, ref, "--checkpoint", ckpt, "--source", "frames:" + data, "--mode", "continuous", "--every", "10",
         "--max-frames", "5", "--window", "2", "--dump", os.path.join(args.out, "dump_continuous"),
         "--out", os.path.join(args.out, "reference_continuous.jsonl")])
    return 0


if __name__ == "__main__":
    sys.exit(main())
