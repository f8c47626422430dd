#!/usr/bin/python3
"""Seeded random detection checkpoint in the official layout, for the reference's scripts.

  /usr/bin/python3 tools/reference/make_random_checkpoint.py --width full|tiny --seed N --out X.pth

(epref/random_checkpoint.py; the project-wide generator is tools/make_random_checkpoint.py.)
"""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import torch  # noqa: E402

from epref.random_checkpoint import detection_state_dict  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--width", choices=("full", "tiny"), default="tiny")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    sd = detection_state_dict(args.seed, args.width)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    torch.save({"meta": {"note": "seeded random weights in the official layout, for tests",
                         "seed": args.seed, "width": args.width}, "state_dict": sd}, args.out)
    n = sum(v.numel() for v in sd.values() if v.is_floating_point())
    print(f"make_random_checkpoint: {args.out}: {len(sd)} keys, {n / 1e6:.2f} M parameters",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
