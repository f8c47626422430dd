#!/usr/bin/env python3
"""The incremental pipeline equals the full recompute on real frames: `embodied bench
--against-full-recompute` on redkitchen with a window short enough to wrap several times; every
frame's boxes must agree (answers_differ 0) and the rolling map must not overflow.

  check_incremental_real.py EMBODIED MODEL FRAMES_DIR

Exits 77 (skip) when the recording is absent.
"""
import json
import os
import subprocess
import sys


def main():
    embodied, model, frames = sys.argv[1:4]
    if not os.path.isdir(frames):
        print(f"skip: no {frames}")
        return 77
    cmd = [embodied, "bench", "--model", model, "--source", f"frames:{frames}", "--frames", "16", "--window", "4",
           "--against-full-recompute", "--json"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1200)
    if r.returncode != 0:
        raise SystemExit(f"FAIL: exit {r.returncode}\n{r.stderr}")
    j = json.loads(r.stdout)
    a = j["against_full_recompute"]
    if a["answers_differ"] != 0:
        raise SystemExit(f"FAIL: {a['answers_differ']} of {j['frames']} answers differ from the full recompute's")
    if j["frames"] != 16 or j["voxel_overflow"] != 0 or not a["total_median_ms"] > 0:
        raise SystemExit(f"FAIL: unexpected report: {json.dumps(j)[:2000]}")
    print(f"{j['frames']} real frames, window 4: every answer equals the full recompute's "
          f"(ratio of medians {a['ratio_of_medians']:.3f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
