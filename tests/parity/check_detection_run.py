#!/usr/bin/env python3
"""Runs `embodied run` on the fixture's inputs and compares its answers with the reference's:
every final box matched (same label, centre/size/yaw within 1e-3) both ways, and per level
the fused features within 1e-4 (multi-view once; continuous with a 2-view window per frame).

    check_detection_run.py EMBODIED FIXTURE_DIR
"""
import json
import os
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(os.path.dirname(ROOT), "shared", "data", "7scenes-redkitchen")


def boxes(answer):
    return np.array([b["center"] + b["size"] + [b["euler_zxy"][0], b["label_id"]] for b in answer["boxes"]],
                    dtype=np.float64).reshape(-1, 8)


def matched(a, b, tol=1e-3):
    n = 0
    for x in a:
        c = b[b[:, 7] == x[7]]
        if len(c) and np.abs(c[:, :7] - x[:7]).max(1).min() < tol:
            n += 1
    return n


def compare(ref_lines, got_lines, ref_dump, got_dump, per_frame):
    failures = 0
    if len(ref_lines) != len(got_lines):
        print(f"answers: reference {len(ref_lines)}, runtime {len(got_lines)}")
        return 1
    for r, g in zip(ref_lines, got_lines):
        R, G = boxes(r), boxes(g)
        m1, m2 = matched(R, G), matched(G, R)
        sub = f"frame_{r['frame']:06d}" if per_frame else ""
        worst = 0.0
        for level in range(4):
            a = np.load(os.path.join(ref_dump, sub, f"fused_level{level}_feats.npy"))
            b = np.load(os.path.join(got_dump, sub, f"fused_level{level}_feats.npy"))
            worst = max(worst, float(np.abs(a - b).max()) if a.shape == b.shape else float("inf"))
        ok = r["frame"] == g["frame"] and m1 == len(R) and m2 == len(G) and worst < 1e-4
        print(f"frame {r['frame']}: reference {len(R)} boxes, runtime {len(G)}, matched {m1}/{m2}, "
              f"fused max |diff| {worst:.2e} {'ok' if ok else 'MISMATCH'}")
        failures += 0 if ok else 1
    return failures


def main():
    embodied, fixture = sys.argv[1], sys.argv[2]
    if not os.path.exists(os.path.join(fixture, "tiny.epm")):
        print("no fixture: skipping")
        return 77
    model = os.path.join(fixture, "tiny.epm")
    env = dict(os.environ, EP_VK_DEVICE=os.environ.get("EP_VK_DEVICE", "llvmpipe"), LTTNG_UST_REGISTER_TIMEOUT="0")
    failures = 0
    for mode, extra, ref_name, ref_dump in (
            ("multiview", ["--every", "20", "--max-frames", "3"], "reference.jsonl", "dump"),
            ("continuous", ["--every", "10", "--max-frames", "5", "--window", "2"], "reference_continuous.jsonl",
             "dump_continuous")):
        out = os.path.join(fixture, f"runtime_{mode}.jsonl")
        dump = os.path.join(fixture, f"runtime_{mode}_dump")
        subprocess.run([embodied, "run", "--model", model, "--source", "frames:" + DATA, "--mode", mode, "--out", out,
                        "--dump", dump, "--quiet"] + extra, check=True, env=env)
        ref = [json.loads(l) for l in open(os.path.join(fixture, ref_name))]
        got = [json.loads(l) for l in open(out)]
        print(f"== {mode}")
        failures += compare(ref, got, os.path.join(fixture, ref_dump), dump, mode == "continuous")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
