#!/usr/bin/env python3
"""Turns an official EmbodiedScan info .pkl (a plain pickle of dicts and numpy arrays) and a
data root into one scene manifest per scan (docs/scene-manifest.md), so the runtime and the
reference can run on the benchmark's scans:

    python3 tools/embodiedscan_to_manifest.py --info embodiedscan_infos_val.pkl --data-root DATA \\
        --out MANIFEST_DIR [--scan NAME ...] [--max-views N]

The info layout (read by EmbodiedScan's embodiedscan_dataset.py): {'metainfo': ..., 'data_list':
[scan, ...]}, each scan with `sample_idx` ('scannet/scene0000_00', '3rscan/...',
'matterport3d/...', 'arkitscenes/...'), `axis_align_matrix`, optional scan-level `cam2img` and
`depth_cam2img`, and `images`: a list of {img_path, depth_path, cam2global, optional cam2img}
with paths relative to the data root. Depth units per metre: 4000 for Matterport3D, else 1000.
Every image is listed, in order (the runtime takes every listed view; --max-views keeps the
official ordered subsample of that many views). Writes MANIFEST_DIR/<scan>.json with paths
relative to the manifest; prints one line per scan. Exit 2 for an unreadable info file.
"""
import argparse
import json
import os
import pickle
import sys

import numpy as np


def as_matrix(m, what):
    a = np.asarray(m, dtype=np.float64)
    if a.shape == (3, 3):
        b = np.eye(4)
        b[:3, :3] = a
        a = b
    if a.shape != (4, 4):
        raise ValueError(f"{what}: expected a 3x3 or 4x4 matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what}: not finite")
    return a.tolist()


def depth_shift(sample_idx):
    return 4000 if sample_idx.split("/")[0] == "matterport3d" else 1000


def ordered_subset(n, views):
    """The official view selection (MultiViewPipeline ordered=True) when there are enough views."""
    step = (n - 1) // (views - 1) if views > 1 else 0
    if step <= 0:
        return list(range(n))
    return list(range(0, n, step))[:views]


def scan_manifest(scan, data_root, out_dir, max_views):
    sample = scan["sample_idx"]
    images = scan.get("images", [])
    if not images:
        raise ValueError("scan has no images")
    chosen = ordered_subset(len(images), max_views) if max_views else list(range(len(images)))
    m = {
        "format": "embodied-scene-manifest",
        "version": 1,
        "name": sample.replace("/", "_"),
        "axis_align_matrix": as_matrix(scan.get("axis_align_matrix", np.eye(4)), "axis_align_matrix"),
        "depth_shift": depth_shift(sample),
        "views": [],
    }
    if "cam2img" in scan:
        m["cam2img"] = as_matrix(scan["cam2img"], "cam2img")
    if "depth_cam2img" in scan:
        m["depth_cam2img"] = as_matrix(scan["depth_cam2img"], "depth_cam2img")
    for i in chosen:
        img = images[i]
        v = {
            "image": os.path.relpath(os.path.join(data_root, img["img_path"]), out_dir),
            "depth": os.path.relpath(os.path.join(data_root, img["depth_path"]), out_dir),
            "cam2global": as_matrix(img["cam2global"], f"images[{i}].cam2global"),
        }
        if "cam2img" in img:
            v["cam2img"] = as_matrix(img["cam2img"], f"images[{i}].cam2img")
        if "depth_cam2img" in img:
            v["depth_cam2img"] = as_matrix(img["depth_cam2img"], f"images[{i}].depth_cam2img")
        if "cam2img" not in v and "cam2img" not in m:
            raise ValueError(f"images[{i}] has no cam2img and the scan has none")
        m["views"].append(v)
    return m


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--info", required=True)
    ap.add_argument("--data-root", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--scan", action="append", help="only these scans (sample_idx or its last part)")
    ap.add_argument("--max-views", type=int, default=0)
    args = ap.parse_args()
    try:
        with open(args.info, "rb") as f:
            info = pickle.load(f)
        scans = info["data_list"] if isinstance(info, dict) else info
    except Exception as e:  # a broken or foreign file: say so, do not trace back
        print(f"embodiedscan_to_manifest: cannot read {args.info}: {e}", file=sys.stderr)
        return 2
    os.makedirs(args.out, exist_ok=True)
    written = failed = 0
    for scan in scans:
        sample = scan.get("sample_idx", "?")
        if args.scan and sample not in args.scan and sample.split("/")[-1] not in args.scan:
            continue
        try:
            m = scan_manifest(scan, args.data_root, args.out, args.max_views)
        except (KeyError, ValueError) as e:
            print(f"{sample}: skipped: {e}", file=sys.stderr)
            failed += 1
            continue
        path = os.path.join(args.out, m["name"] + ".json")
        with open(path, "w") as f:
            json.dump(m, f, indent=1)
        print(f"{sample}: {len(m['views'])} views -> {path}")
        written += 1
    print(f"{written} manifests written, {failed} scans skipped")
    return 0 if written or not failed else 1


if __name__ == "__main__":
    sys.exit(main())
