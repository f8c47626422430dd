#!/usr/bin/env python3
"""Writes a seeded random occupancy model at micro widths (a custom variant, every official
layer kept, one block per stage, an 8-channel neck) for the tests that push many frames
through the whole predictor: the zero-allocation test and incremental-against-recomputed.

    make_occupancy_micro.py --out DIR      (writes DIR/micro_occ.epm)

Needs no data set.
"""
import argparse
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "tools"))
import convert_checkpoint as cc  # noqa: E402
import make_random_checkpoint as mrc  # noqa: E402
import model_defs as md  # noqa: E402

MICRO = {"image.stem_channels": 4, "image.stage_planes": [4, 4, 4, 4], "image.stage_blocks": [1, 1, 1, 1],
         "fpn.out_channels": 4, "sparse.stem_channels": 4, "sparse.stage_channels": [4, 4, 4, 4],
         "sparse.stage_blocks": [1, 1, 1, 1], "neck.in_channels": 8, "neck.out_channels": 4}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    h = md.variant_hyper("occupancy", "tiny")
    h.update(MICRO)
    sd = mrc.random_state_dict("occupancy", h, args.seed)
    cc.convert("occupancy", sd, os.path.join(args.out, "micro_occ.epm"), "fp32", None, None, None)
    return 0


if __name__ == "__main__":
    sys.exit(main())
