#!/usr/bin/env python3
"""`embodied run` and `embodied bench` with --poses odometry on a recorded sequence.

    check_odometry.py run EMBODIED MODEL SEQUENCE_DIR
    check_odometry.py bench EMBODIED MODEL SEQUENCE_DIR

run: every answer has the "odometry" latency, the odometry counters and world.up_in_first_camera
(a unit vector); --trajectory-out has one TUM line per frame, and the motion it gives from the
first frame to the last agrees with the sequence's own poses (frame-XXXXXX.pose.txt), which the
odometry never reads. bench: the "odometry" stage is reported beside the detector's.

Exits 77 (skip) when the sequence is absent (../shared/data).
"""
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np

EVERY, FRAMES = 3, 10  # frames 0, 3, ..., 27: about 4.8 cm and 2.6 degrees of camera motion


def run(cmd):
    env = dict(os.environ, LTTNG_UST_REGISTER_TIMEOUT="0")
    r = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        print(" ".join(cmd))
        print(r.stderr)
    return r


def pose_from_tum(values):
    t = np.array(values[0:3])
    x, y, z, w = values[3:7]
    rot = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = rot, t
    return m


def angle_deg(r):
    return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(r) - 1) / 2))))


def check_run(embodied, model, seq):
    with tempfile.TemporaryDirectory() as tmp:
        out, traj = os.path.join(tmp, "answers.jsonl"), os.path.join(tmp, "trajectory.txt")
        r = run([embodied, "run", "--model", model, "--source", "frames:" + seq, "--out", out, "--quiet",
                 "--poses", "odometry", "--trajectory-out", traj, "--every", str(EVERY), "--max-frames", str(FRAMES)])
        if r.returncode != 0:
            return 1
        answers = [json.loads(l) for l in open(out)]
        # The header comment first, then a line per frame (a comment for a frame without a pose).
        lines = [l.split() for l in open(traj) if l.strip() and not l.startswith("# timestamp")]
    if len(answers) != FRAMES:
        print(f"expected {FRAMES} answers, got {len(answers)}")
        return 1
    for a in answers:
        c = a["counters"]
        if not {"odometry_lost", "odometry_resets", "waiting_for_up"} <= set(c):
            print(f"frame {a['frame']}: odometry counters missing: {sorted(c)}")
            return 1
        if c["odometry_lost"] or c["waiting_for_up"] or c["refused_frames"]:
            print(f"frame {a['frame']}: frames lost on a slow, smooth sequence: {c}")
            return 1
        if "odometry" not in a["latency_ms"]:
            print(f"frame {a['frame']}: no odometry latency: {sorted(a['latency_ms'])}")
            return 1
        up = a.get("world", {}).get("up_in_first_camera")
        if not up or len(up) != 3 or abs(math.sqrt(sum(v * v for v in up)) - 1) > 1e-4:
            print(f"frame {a['frame']}: world.up_in_first_camera is not a unit vector: {up}")
            return 1
    if len(lines) != FRAMES or any(l[0].startswith("#") or len(l) != 8 for l in lines):
        print(f"expected {FRAMES} TUM lines of 8 numbers, got {lines}")
        return 1
    # Both trajectories' motion from the first frame to the last: the same in any world.
    ours = [pose_from_tum([float(v) for v in l[1:]]) for l in lines]
    truth = [np.loadtxt(os.path.join(seq, f"frame-{i * EVERY:06d}.pose.txt")) for i in (0, FRAMES - 1)]
    a = np.linalg.inv(ours[0]) @ ours[-1]
    b = np.linalg.inv(truth[0]) @ truth[1]
    moved = np.linalg.norm(b[:3, 3])
    dt = np.linalg.norm(a[:3, 3] - b[:3, 3])
    dr = angle_deg(a[:3, :3].T @ b[:3, :3])
    print(f"{FRAMES} answers; motion {moved * 100:.2f} cm, odometry off by {dt * 1000:.1f} mm, {dr:.2f} deg")
    if dt > 0.015 or dr > 1.5:
        print("the odometry's motion disagrees with the sequence's poses")
        return 1
    return 0


def check_bench(embodied, model, seq):
    r = run([embodied, "bench", "--model", model, "--source", "frames:" + seq, "--frames", "4", "--poses", "odometry",
             "--json"])
    if r.returncode != 0:
        return 1
    report = json.loads(r.stdout)
    stages = report["latency_ms"]
    if "odometry" not in stages or stages["odometry"]["samples"] != 3:
        print(f"no odometry stage with 3 samples (the first frame is kept out): {stages}")
        return 1
    if report["refused_frames"]:
        print(f"frames refused: {report['refused_frames']}")
        return 1
    print(f"odometry median {stages['odometry']['median']:.0f} ms of {stages['total']['median']:.0f} ms per frame")
    return 0


def main():
    what, embodied, model, seq = sys.argv[1:5]
    if not os.path.isdir(seq):
        print(f"{seq}: absent, skipping")
        return 77
    return check_run(embodied, model, seq) if what == "run" else check_bench(embodied, model, seq)


if __name__ == "__main__":
    sys.exit(main())
