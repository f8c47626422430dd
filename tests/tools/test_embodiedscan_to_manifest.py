#!/usr/bin/env python3
"""tools/embodiedscan_to_manifest.py on a hand-made info .pkl in the official layout: the
manifest it writes is read back by the reference's manifest reader with the same matrices,
paths and depth scale; bad scans are skipped with a reason; a broken pkl is refused."""
import json
import os
import pickle
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TOOL = os.path.join(ROOT, "tools", "embodiedscan_to_manifest.py")
sys.path.insert(0, os.path.join(ROOT, "tools", "reference"))


def main():
    from epref import manifest  # noqa: E402
    with tempfile.TemporaryDirectory() as tmp:
        root = os.path.join(tmp, "data")
        os.makedirs(os.path.join(root, "scannet", "posed_images", "scene0000_00"))
        for i in range(3):
            for ext in ("jpg", "png"):
                open(os.path.join(root, "scannet", "posed_images", "scene0000_00", f"{i:05d}.{ext}"), "wb").close()
        align = np.eye(4)
        align[:3, 3] = [1.0, -2.0, 0.5]
        k = np.array([[577.0, 0, 319.5, 0], [0, 578.0, 239.5, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
        poses = [np.eye(4) for _ in range(3)]
        for i, p in enumerate(poses):
            p[0, 3] = 0.1 * i
        info = {"metainfo": {"categories": {"chair": 1}}, "data_list": [
            {"sample_idx": "scannet/scene0000_00", "axis_align_matrix": align, "cam2img": k, "depth_cam2img": k,
             "images": [{"img_path": f"scannet/posed_images/scene0000_00/{i:05d}.jpg",
                         "depth_path": f"scannet/posed_images/scene0000_00/{i:05d}.png",
                         "cam2global": poses[i], "visible_instance_ids": []} for i in range(3)]},
            {"sample_idx": "matterport3d/x/region0", "images": [{"img_path": "a.jpg", "depth_path": "a.png",
                                                                  "cam2global": np.eye(4)}]},  # no intrinsics
        ]}
        pkl = os.path.join(tmp, "info.pkl")
        with open(pkl, "wb") as f:
            pickle.dump(info, f)
        out = os.path.join(tmp, "manifests")
        r = subprocess.run([sys.executable, TOOL, "--info", pkl, "--data-root", root, "--out", out],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert "skipped" in r.stderr, "the scan without intrinsics must be skipped with a reason"
        path = os.path.join(out, "scannet_scene0000_00.json")
        m = json.load(open(path))
        assert m["depth_shift"] == 1000 and len(m["views"]) == 3
        scene = manifest.read_manifest(path)
        assert len(scene.views) == 3
        assert np.allclose(scene.axis_align, align)
        assert np.allclose(scene.views[2].cam2global, poses[2])
        assert np.allclose(scene.views[0].cam2img, k)
        assert os.path.exists(scene.views[1].image)
        # The official ordered subsample.
        r = subprocess.run([sys.executable, TOOL, "--info", pkl, "--data-root", root, "--out", out, "--max-views", "2",
                            "--scan", "scene0000_00"], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert len(json.load(open(path))["views"]) == 2
        # A broken pkl.
        with open(pkl, "wb") as f:
            f.write(b"not a pickle")
        r = subprocess.run([sys.executable, TOOL, "--info", pkl, "--data-root", root, "--out", out],
                           capture_output=True, text=True)
        assert r.returncode == 2 and "cannot read" in r.stderr
    print("ok")
    return 0


if __name__ == "__main__":
    sys.exit(main())
