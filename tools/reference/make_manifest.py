#!/usr/bin/python3
"""Writes a scene manifest (docs/scene-manifest.md) with explicit points for any source.

  /usr/bin/python3 tools/reference/make_manifest.py --source frames:DIR|manifest:PATH \
      --out OUTDIR [--every K] [--max-frames N] [--no-points]

OUTDIR/manifest.json lists the selected views (image and depth paths relative to OUTDIR), the
axis alignment, intrinsics and poses. Unless --no-points, it also stores the points the
reference would compute from depth (tools/reference/NOTES.md section 2): every view's
10 000-point sample as points/view_XXXXXX.npy (`views[i].points`, continuous mode) and the
multi-view sample as points/scene.npy (`points`), so the runtime and the reference read
exactly the same points.
"""
import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

from epref.depth_points import sample_scene  # noqa: E402
from epref.pipeline import depth_points, load_points  # noqa: E402
from epref.sources import open_source  # noqa: E402


def rows(m):
    return [[float(v) for v in r] for r in np.asarray(m)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--source", required=True)
    ap.add_argument("--out", required=True, help="output folder")
    ap.add_argument("--every", type=int, default=1)
    ap.add_argument("--max-frames", type=int)
    ap.add_argument("--no-points", action="store_true")
    args = ap.parse_args(argv)
    try:
        scene = open_source(args.source).select(args.every, args.max_frames)
    except (OSError, ValueError) as e:
        print(f"make_manifest: {e}", file=sys.stderr)
        return 2
    out = os.path.abspath(args.out)
    os.makedirs(os.path.join(out, "points"), exist_ok=True)
    views, clouds = [], []
    for v in scene.views:
        entry = {"image": os.path.relpath(v.image, out), "depth": os.path.relpath(v.depth, out),
                 "cam2img": rows(v.cam2img), "depth_cam2img": rows(v.depth_cam2img),
                 "cam2global": rows(v.cam2global)}
        if v.timestamp is not None:
            entry["timestamp"] = v.timestamp
        if not args.no_points:
            pts = load_points(v.points) if v.points else depth_points(scene, v)
            name = f"points/view_{v.source_index:06d}.npy"
            np.save(os.path.join(out, name), pts)
            entry["points"] = name
            clouds.append(pts)
        views.append(entry)
    doc = {"format": "embodied-scene-manifest", "version": 1, "name": scene.name,
           "axis_align_matrix": rows(scene.axis_align), "depth_shift": scene.depth_shift,
           "views": views}
    if not args.no_points:
        scene_pts = load_points(scene.points) if scene.points else sample_scene(np.concatenate(clouds))
        np.save(os.path.join(out, "points", "scene.npy"), scene_pts)
        doc["points"] = "points/scene.npy"
    with open(os.path.join(out, "manifest.json"), "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=1)
    print(f"make_manifest: {len(views)} views -> {os.path.join(out, 'manifest.json')}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
