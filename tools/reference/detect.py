#!/usr/bin/python3
"""PyTorch reference of the EmbodiedScan detector: a source in, boxes and every tensor out.

  /usr/bin/python3 tools/reference/detect.py --checkpoint X.pth \
      --source manifest:PATH|frames:DIR --mode multiview|continuous \
      [--dump DIR] [--out FILE.jsonl|-] [--max-frames N] [--every K] [--threads N] \
      [--keep-pitch-roll]
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import torch  # noqa: E402

from epref.checkpoint import CheckpointError, load_checkpoint  # noqa: E402
from epref.detector import Detector, DetectorConfig  # noqa: E402
from epref.jsonl import answer_record, write_line  # noqa: E402
from epref.pipeline import run_source  # noqa: E402
from epref.sources import open_source  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", required=True, help="official .pth (weights under state_dict)")
    ap.add_argument("--source", required=True, help="manifest:PATH or frames:DIR")
    ap.add_argument("--mode", choices=("multiview", "continuous"), default="multiview")
    ap.add_argument("--dump", help="write every intermediate tensor under DIR (docs/dump-names.md)")
    ap.add_argument("--out", help="JSON lines, one per answer ('-' = stdout)")
    ap.add_argument("--max-frames", type=int, help="use at most N views (after --every)")
    ap.add_argument("--every", type=int, default=1, help="use every K-th view")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (1 = deterministic)")
    ap.add_argument("--window", type=int, help="continuous: fuse only the last N views (default: all)")
    ap.add_argument("--keep-pitch-roll", action="store_true",
                    help="output the decoded pitch and roll instead of the official zeros")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    log = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    try:
        scene = open_source(args.source).select(args.every, args.max_frames)
        if not scene.views:
            raise ValueError("no views selected")
        state_dict, names = load_checkpoint(args.checkpoint)
        detector = Detector(state_dict, DetectorConfig(mode=args.mode))
    except (OSError, ValueError, KeyError, CheckpointError) as e:
        print(f"detect: {e}", file=sys.stderr)
        return 2
    out = None
    if args.out == "-":
        out = sys.stdout
    elif args.out:
        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        out = open(args.out, "w", encoding="utf-8")
    try:
        with torch.no_grad():
            for answer in run_source(scene, detector, args.dump, log, window=args.window):
                if out:
                    write_line(out, answer_record(answer, names, args.keep_pitch_roll))
    except (OSError, ValueError) as e:
        print(f"detect: {e}", file=sys.stderr)
        return 1
    finally:
        if out and out is not sys.stdout:
            out.close()
    unused = detector.p.unused()
    if unused:
        log(f"detect: warning: {len(unused)} checkpoint tensors unused, e.g. {unused[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
