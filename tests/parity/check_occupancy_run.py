#!/usr/bin/env python3
"""Runs `embodied run --task occupancy` on the fixture's inputs and compares its answers with the
reference's: per answer the image volume and counts, the densified point volume, the neck output
and the logits within tolerance, and >= 99.9 % of the cells with the reference's label (from the
JSON lines' labels_b64 and the dumps). Multi-view once; continuous with a 2-view image window
over 5 frames (three evictions: the incremental volume against the batch over each window).
The multi-view run also writes the top-down PNG and the PLY of occupied cells: checked against
its labels.

    check_occupancy_run.py EMBODIED FIXTURE_DIR
"""
import base64
import json
import os
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(os.path.dirname(ROOT), "shared", "data", "7scenes-redkitchen")
AGREEMENT = 0.999
# fp32 through ResNet-50 + FPN, the sparse backbone, the 3D neck: relative to each tensor's scale.
TOLERANCE = {"image_volume": 2e-4, "point_volume": 2e-4, "neck_out0": 5e-4, "occ_logits": 5e-4}


def labels_of(answer):
    o = answer["occupancy"]
    return np.frombuffer(base64.b64decode(o["labels_b64"]), np.uint8).reshape(o["shape"])


def compare(ref_lines, got_lines, ref_dump, got_dump, per_frame):
    failures = 0
    if len(ref_lines) != len(got_lines):
        print(f"answers: reference {len(ref_lines)}, runtime {len(got_lines)}")
        return 1
    for r, g in zip(ref_lines, got_lines):
        sub = f"frame_{r['frame']:06d}" if per_frame else ""
        ok = r["frame"] == g["frame"]
        for key in ("shape", "origin", "cell_size", "class_names"):
            ok &= r["occupancy"][key] == g["occupancy"][key] or np.allclose(r["occupancy"][key], g["occupancy"][key])
        lr, lg = labels_of(r), labels_of(g)
        agree = float((lr == lg).mean())
        ok &= agree >= AGREEMENT
        worst = {}
        for name, tol in TOLERANCE.items():
            a = np.load(os.path.join(ref_dump, sub, name + ".npy"))
            b = np.load(os.path.join(got_dump, sub, name + ".npy"))
            if a.shape != b.shape:
                worst[name] = float("inf")
                ok = False
                continue
            scale = max(float(np.abs(a).max()), 1e-6)
            worst[name] = float(np.abs(a - b).max()) / scale
            ok &= worst[name] < tol
        cr = np.load(os.path.join(ref_dump, sub, "image_count.npy"))
        cg = np.load(os.path.join(got_dump, sub, "image_count.npy"))
        ok &= np.array_equal(cr, cg)
        dl = np.load(os.path.join(got_dump, sub, "occ_labels.npy"))
        ok &= np.array_equal(dl, lg.astype(np.int32))
        print(f"frame {r['frame']}: labels agree on {agree * 100:.3f} % of cells, counts "
              f"{'equal' if np.array_equal(cr, cg) else 'DIFFER'}, relative max |diff| "
              + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()) + (" ok" if ok else " MISMATCH"))
        failures += 0 if ok else 1
    return failures


def check_png_ply(answer, png_dir, ply_dir):
    import cv2
    labels = labels_of(answer)
    name = f"occupancy_{answer['frame']:06d}"
    img = cv2.imread(os.path.join(png_dir, name + ".png"))
    ok = img is not None and img.shape == (labels.shape[1] * 8, labels.shape[0] * 8, 3)
    with open(os.path.join(ply_dir, name + ".ply")) as f:
        text = f.read()
    head, body = text.split("end_header\n")
    vertices = int(head.split("element vertex ")[1].split()[0])
    rows = [r.split() for r in body.splitlines()]
    ok &= vertices == int((labels > 0).sum()) == len(rows)
    o = answer["occupancy"]
    for r in rows[:50]:
        cell = [int((float(r[a]) - o["origin"][a]) / o["cell_size"]) for a in range(3)]
        ok &= int(r[6]) == int(labels[cell[0], cell[1], cell[2]]) != 0
    print(f"png {None if img is None else img.shape}, ply {vertices} vertices:", "ok" if ok else "MISMATCH")
    return 0 if ok else 1


def main():
    embodied, fixture = sys.argv[1], sys.argv[2]
    model = os.path.join(fixture, "tiny_occ.epm")
    if not os.path.exists(model):
        print("no fixture: skipping")
        return 77
    env = dict(os.environ, EP_VK_DEVICE=os.environ.get("EP_VK_DEVICE", "llvmpipe"), LTTNG_UST_REGISTER_TIMEOUT="0")
    failures = 0
    png, ply = os.path.join(fixture, "runtime_png"), os.path.join(fixture, "runtime_ply")
    for mode, extra, ref_name, ref_dump in (
            ("multiview", ["--every", "20", "--max-frames", "3", "--png", png, "--ply", ply], "reference.jsonl", "dump"),
            ("continuous", ["--every", "10", "--max-frames", "5", "--window", "2"], "reference_continuous.jsonl",
             "dump_continuous")):
        out = os.path.join(fixture, f"runtime_{mode}.jsonl")
        dump = os.path.join(fixture, f"runtime_{mode}_dump")
        subprocess.run([embodied, "run", "--task", "occupancy", "--model", model, "--source", "frames:" + DATA,
                        "--mode", mode, "--out", out, "--dump", dump, "--quiet"] + extra, check=True, env=env)
        ref = [json.loads(l) for l in open(os.path.join(fixture, ref_name))]
        got = [json.loads(l) for l in open(out)]
        print(f"== {mode}")
        failures += compare(ref, got, os.path.join(fixture, ref_dump), dump, mode == "continuous")
        if mode == "multiview":
            failures += check_png_ply(got[0], png, ply)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
