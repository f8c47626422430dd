#!/usr/bin/python3
"""Per-frame latency of the reference in continuous mode (the official recompute-everything
semantics: after k frames, the whole network on views 0..k-1), by stage, at chosen k.

  /usr/bin/python3 tools/reference/bench_continuous.py --checkpoint X.pth \
      [--source frames:DIR] [--after 5,25,50,100] [--threads N] [--json FILE]

Only the answers after the listed frame counts are computed (an answer depends on its views
alone). `image` is the new view's ResNet time, `image_all` the ResNet over views 0..k-1 that
a recompute-everything pipeline would pay; `network` is voxelization to NMS.
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import torch  # noqa: E402

from epref.checkpoint import load_checkpoint  # noqa: E402
from epref.detector import Detector, DetectorConfig  # noqa: E402
from epref.pipeline import run_source  # noqa: E402
from epref.sources import open_source  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--checkpoint", required=True)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    ap.add_argument("--source", default="frames:" + os.path.join(root, "..", "shared", "data",
                                                                  "7scenes-redkitchen"))
    ap.add_argument("--after", default="5,25,50,100", help="frame counts to answer after")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    after = [int(v) for v in args.after.split(",")]
    scene = open_source(args.source).select(1, max(after))
    sd, _ = load_checkpoint(args.checkpoint)
    det = Detector(sd, DetectorConfig(mode="continuous"))
    rows = []
    with torch.no_grad():
        for a in run_source(scene, det, answer_at={k - 1 for k in after}):
            ms = a.det.latency_ms
            network = ms["total"]
            rows.append({"frames": a.frame + 1, "points": a.num_points, "boxes": len(a.det.scores),
                         "image": ms["image"], "image_all": ms["image_views_0_to_k"],
                         "backbone3d": ms["backbone3d"], "fusion": ms["fusion"], "head": ms["head"],
                         "nms": ms["nms"], "network": network})
            r = rows[-1]
            print(f"after {r['frames']:4d} frames: {r['points']:7d} points, image {r['image']:7.0f} ms "
                  f"(all views {r['image_all']:8.0f}), backbone3d {r['backbone3d']:7.0f}, fusion "
                  f"{r['fusion']:6.0f}, head {r['head']:7.0f}, nms {r['nms']:6.0f}, network "
                  f"{network:7.0f} ms, {r['boxes']} boxes", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"threads": args.threads, "rows": rows}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
