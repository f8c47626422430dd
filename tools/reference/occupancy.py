#!/usr/bin/python3
"""PyTorch reference of the EmbodiedScan occupancy network: a source in, label grids out.

  /usr/bin/python3 tools/reference/occupancy.py --checkpoint X.pth \
      --source manifest:PATH|frames:DIR --mode multiview|continuous \
      [--dump DIR] [--out FILE.jsonl|-] [--max-frames N] [--every K] [--window N] [--threads N]
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import torch  # noqa: E402

from epref.checkpoint import CheckpointError, load_checkpoint  # noqa: E402
from epref.jsonl import write_line  # noqa: E402
from epref.occ_pipeline import occupancy_record, run_occupancy_source  # noqa: E402
from epref.occupancy import OccupancyNet  # noqa: E402
from epref.sources import open_source  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# Weights the inference path never reads (the official FPN outputs 1..3, the neck's and head's
# coarser levels, which feed training losses only).
UNUSED_PREFIXES = ("neck.fpn_convs.1.", "neck.fpn_convs.2.", "neck.fpn_convs.3.", "neck_3d.out_block_1.",
                   "neck_3d.out_block_2.", "bbox_head.occ.1.", "bbox_head.occ.2.")


def class_names(from_checkpoint):
    """'empty' + the 80 official names (the checkpoint's, else models/occupancy.json's)."""
    if from_checkpoint and len(from_checkpoint) == 80:
        return ["empty"] + list(from_checkpoint)
    with open(os.path.join(ROOT, "models", "occupancy.json"), encoding="utf-8") as f:
        return json.load(f)["class_names"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", required=True, help="official .pth (weights under state_dict)")
    ap.add_argument("--source", required=True, help="manifest:PATH or frames:DIR")
    ap.add_argument("--mode", choices=("multiview", "continuous"), default="multiview")
    ap.add_argument("--dump", help="write every intermediate tensor under DIR (docs/dump-names.md)")
    ap.add_argument("--out", help="JSON lines, one per answer ('-' = stdout)")
    ap.add_argument("--max-frames", type=int, help="use at most N views (after --every)")
    ap.add_argument("--every", type=int, default=1, help="use every K-th view")
    ap.add_argument("--window", type=int, help="continuous: fuse only the last N views' images (default: all)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (1 = deterministic)")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    log = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    try:
        scene = open_source(args.source).select(args.every, args.max_frames)
        if not scene.views:
            raise ValueError("no views selected")
        state_dict, names = load_checkpoint(args.checkpoint)
        net = OccupancyNet(state_dict)
    except (OSError, ValueError, KeyError, CheckpointError) as e:
        print(f"occupancy: {e}", file=sys.stderr)
        return 2
    names = class_names(names)
    out = None
    if args.out == "-":
        out = sys.stdout
    elif args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        out = open(args.out, "w", encoding="utf-8")
    try:
        with torch.no_grad():
            for answer in run_occupancy_source(scene, net, args.mode, args.dump, log, window=args.window):
                if out:
                    write_line(out, occupancy_record(answer, names))
    except (OSError, ValueError) as e:
        print(f"occupancy: {e}", file=sys.stderr)
        return 1
    finally:
        if out and out is not sys.stdout:
            out.close()
    unused = [k for k in net.p.unused(("backbone.", "neck.", "backbone_3d.", "neck_3d.", "bbox_head."))
              if not k.startswith(UNUSED_PREFIXES)]
    if unused:
        log(f"occupancy: warning: {len(unused)} checkpoint tensors unused, e.g. {unused[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
