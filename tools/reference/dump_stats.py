#!/usr/bin/python3
"""Activation scale of a multi-view detect.py dump: rms per stage, box counts, finiteness.

  /usr/bin/python3 tools/reference/dump_stats.py DUMP_DIR [--json FILE]

For checking that a (random) checkpoint keeps activations O(1) through the 2D backbone, the
sparse backbone, the fusion and the head, and scores a moderate number of boxes. Names are
those of docs/dump-names.md; logits are reported as the rms of their deviation from the
class prior (the class bias), the centerness as its rms.
"""
import argparse
import glob
import json
import math
import os
import sys

import numpy as np

PRIOR = -math.log(99.0)


def _rms(a: np.ndarray) -> float:
    a = np.asarray(a, dtype=np.float64)
    return float(np.sqrt(np.mean(a * a))) if a.size else 0.0


def dump_stats(d: str) -> dict:
    """{'rms': {stage: rms}, 'rows': {stage: n}, 'boxes': n, 'candidates': n, 'finite': bool}."""
    def load(name):
        return np.load(os.path.join(d, name + ".npy"))

    rms, rows = {}, {}
    views = sorted(glob.glob(os.path.join(d, "views", "view_*")))
    levels = len(glob.glob(os.path.join(d, "sparse_level*_feats.npy")))
    finite = True
    for l in range(levels):
        maps = [np.load(os.path.join(v, f"image_level{l}.npy")) for v in views]
        rms[f"image_level{l}"] = _rms(np.concatenate([m.ravel() for m in maps])) if maps else 0.0
    for l in range(levels):
        for name in (f"sparse_level{l}_feats", f"image_level{l}_feats", f"fused_level{l}_feats"):
            a = load(name)
            rms[name], rows[name] = _rms(a), len(a)
            finite &= bool(np.isfinite(a).all())
    for l in range(levels - 1, -1, -1):
        names = [f"head_level{l}_out_feats"]
        if l < levels - 1:
            names = [f"head_level{l}_up_feats", f"head_level{l}_union_feats"] + names
        for name in names:
            a = load(name)
            rms[name], rows[name] = _rms(a), len(a)
            finite &= bool(np.isfinite(a).all())
        rms[f"head_level{l}_center"] = _rms(load(f"head_level{l}_center"))
        rms[f"head_level{l}_cls_dev"] = _rms(load(f"head_level{l}_cls") - PRIOR)
        rms[f"head_level{l}_reg"] = _rms(load(f"head_level{l}_reg"))
        pred = load(f"head_level{l}_bbox_pred")
        finite &= bool(np.isfinite(pred).all())
    scores = load("prenms_scores")
    boxes = load("boxes")
    finite &= bool(np.isfinite(load("prenms_boxes")).all()) and bool(np.isfinite(boxes).all())
    return {"rms": rms, "rows": rows, "candidates": int(len(scores)),
            "pairs_above_threshold": int((scores > np.float32(0.01)).sum()),
            "boxes": int(len(boxes)), "finite": finite}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dump", help="a detect.py --dump folder (multi-view mode)")
    ap.add_argument("--json", help="also write the figures as JSON")
    args = ap.parse_args(argv)
    try:
        s = dump_stats(args.dump)
    except (OSError, ValueError) as e:
        print(f"dump_stats: {e}", file=sys.stderr)
        return 2
    for k, v in s["rms"].items():
        n = s["rows"].get(k)
        print(f"{k:28s} rms {v:8.3f}" + (f"  ({n} rows)" if n is not None else ""))
    print(f"candidates {s['candidates']}, (candidate, class) pairs above 0.01: "
          f"{s['pairs_above_threshold']}, final boxes {s['boxes']}, all finite: {s['finite']}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(s, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
