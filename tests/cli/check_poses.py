#!/usr/bin/env python3
"""`embodied run --poses`: a separate pose source replaces the source's own poses, and a bad pose
refuses its frame only.

    check_poses.py EMBODIED MODEL SEVEN_SCENES_DIR TUM_LAYOUT_DIR

- matrices:FILE holding the recording's own poses gives the recording's answers;
- the same file with a non-rigid and a NaN matrix refuses those two frames, says why on stderr,
  and answers the others;
- tum:FILE and tum:- (the trajectory streamed on stdin, as a robot's odometry would be) on the
  TUM layout give the layout's own answers.
Exits 77 (skip) when the data is absent.
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

FRAMES = 5


def run(embodied, model, source, extra, tmp, name, stdin=None):
    out = os.path.join(tmp, name + ".jsonl")
    env = dict(os.environ, LTTNG_UST_REGISTER_TIMEOUT="0")
    r = subprocess.run([embodied, "run", "--model", model, "--source", source, "--out", out, "--quiet",
                        "--max-frames", str(FRAMES)] + extra, env=env, capture_output=True, text=True, input=stdin)
    if r.returncode != 0:
        raise SystemExit(f"{name}: exit {r.returncode}\n{r.stderr}")
    return [json.loads(l) for l in open(out)], r.stderr


def same(a, b):
    if len(a["boxes"]) != len(b["boxes"]):
        return False
    for x, y in zip(a["boxes"], b["boxes"]):
        if x["label_id"] != y["label_id"]:
            return False
        u = np.array(x["center"] + x["size"] + x["euler_zxy"] + [x["score"]])
        v = np.array(y["center"] + y["size"] + y["euler_zxy"] + [y["score"]])
        if np.abs(u - v).max() > 1e-4:
            return False
    return True


def expect_same(name, got, want):
    if [a["frame"] for a in got] != [a["frame"] for a in want]:
        raise SystemExit(f"{name}: answers of frames {[a['frame'] for a in got]}, want {[a['frame'] for a in want]}")
    for a, b in zip(got, want):
        if not same(a, b):
            raise SystemExit(f"{name}: frame {a['frame']}: {len(a['boxes'])} boxes differ from the {len(b['boxes'])} wanted")
    print(f"{name}: {len(got)} answers equal to the source's own poses")


def main():
    embodied, model, frames_dir, tum_dir = sys.argv[1:5]
    if not os.path.isdir(frames_dir) or not os.path.isdir(tum_dir):
        print("data absent, skipping")
        return 77
    with tempfile.TemporaryDirectory() as tmp:
        base, _ = run(embodied, model, "frames:" + frames_dir, [], tmp, "frames")
        stems = sorted(f[: -len(".pose.txt")] for f in os.listdir(frames_dir) if f.endswith(".pose.txt"))[:FRAMES]
        poses = [np.loadtxt(os.path.join(frames_dir, s + ".pose.txt")) for s in stems]

        def write_matrices(name, mats):
            path = os.path.join(tmp, name)
            with open(path, "w") as f:
                for m in mats:
                    f.write("\n".join(" ".join(f"{v:.17g}" for v in row) for row in m) + "\n\n")
            return path

        good = write_matrices("poses.txt", poses)
        got, _ = run(embodied, model, "frames:" + frames_dir, ["--poses", "matrices:" + good], tmp, "matrices")
        expect_same("matrices", got, base)

        bad = [p.copy() for p in poses]
        bad[2][:3, :3] *= 1.1       # a scaled rotation: not rigid
        bad[3][0, 3] = float("nan")
        path = write_matrices("bad.txt", bad)
        got, err = run(embodied, model, "frames:" + frames_dir, ["--poses", "matrices:" + path], tmp, "bad_matrices")
        if [a["frame"] for a in got] != [0, 1, 4]:
            raise SystemExit(f"bad poses: answers of frames {[a['frame'] for a in got]}, want [0, 1, 4]\n{err}")
        if got[-1]["counters"]["refused_frames"] != 2 or err.count("\n") < 2:
            raise SystemExit(f"bad poses: {got[-1]['counters']} and stderr:\n{err}")
        expect_same("bad poses (frames before them)", got[:2], base[:2])
        print(f"bad poses: frames 2 and 3 refused, told:\n{err.strip()}")

        own, _ = run(embodied, model, "tum:" + tum_dir, [], tmp, "tum")
        trajectory = os.path.join(tum_dir, "groundtruth.txt")
        got, _ = run(embodied, model, "tum:" + tum_dir, ["--poses", "tum:" + trajectory], tmp, "tum_file")
        expect_same("tum:FILE", got, own)
        got, _ = run(embodied, model, "tum:" + tum_dir, ["--poses", "tum:-"], tmp, "tum_stdin", stdin=open(trajectory).read())
        expect_same("tum:- (stdin)", got, own)
    return 0


if __name__ == "__main__":
    sys.exit(main())
