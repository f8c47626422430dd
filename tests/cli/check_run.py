#!/usr/bin/env python3
"""Runs `embodied run` on a source and checks it answered every frame with the documented keys.

    check_run.py EMBODIED MODEL SOURCE EXPECTED_ANSWERS [extra embodied args...]

Exits 77 (skip) when the source is a directory that is absent (../shared/data, or a layout
written from it).
"""
import json
import os
import subprocess
import sys
import tempfile

KEYS = {"frame", "timestamp", "boxes", "latency_ms", "memory", "counters"}
BOX_KEYS = {"center", "size", "euler_zxy", "label", "label_id", "score"}


def main():
    embodied, model, source, expected = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    extra = sys.argv[5:]
    scheme, _, path = source.partition(":")
    if scheme in ("frames", "manifest", "tum", "scannet", "demo") and not os.path.exists(path):
        print(f"{source}: absent, skipping")
        return 77
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "answers.jsonl")
        env = dict(os.environ, LTTNG_UST_REGISTER_TIMEOUT="0")
        r = subprocess.run([embodied, "run", "--model", model, "--source", source, "--out", out, "--quiet"] + extra,
                           env=env, capture_output=True, text=True)
        if r.returncode != 0:
            print(r.stderr)
            return 1
        lines = [json.loads(l) for l in open(out)]
    if len(lines) != expected:
        print(f"expected {expected} answers, got {len(lines)}")
        return 1
    for a in lines:
        missing = KEYS - set(a)
        if missing:
            print(f"answer of frame {a.get('frame')} lacks {missing}")
            return 1
        for b in a["boxes"]:
            if BOX_KEYS - set(b):
                print(f"a box lacks {BOX_KEYS - set(b)}")
                return 1
        if not {"host_bytes", "device_bytes"} <= set(a["memory"]):
            print("memory keys missing")
            return 1
        if not {"dropped_frames", "refused_frames", "voxel_overflow"} <= set(a["counters"]):
            print("counter keys missing")
            return 1
    frames = [a["frame"] for a in lines]
    if "--every" not in extra and "multiview" not in extra and frames != list(range(expected)):
        print(f"answers are not of frames 0..{expected - 1} in order: {frames}")
        return 1
    last = lines[-1]["counters"]
    if last["refused_frames"] or last["dropped_frames"]:
        print(f"a recorded source lost frames: {last}")
        return 1
    print(f"{len(lines)} answers, frames {frames[:5]}..., {sum(len(a['boxes']) for a in lines)} boxes in all")
    return 0


if __name__ == "__main__":
    sys.exit(main())
