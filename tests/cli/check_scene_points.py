#!/usr/bin/env python3
"""A manifest's scene-level "points" are multi-view mode's network input, exactly as given
(docs/scene-manifest.md): on real views whose depth gives other points, `embodied run --mode
multiview` must feed the network the given points and nothing else, for every task.

    check_scene_points.py EMBODIED DETECTION_MODEL OCCUPANCY_MODEL FRAMES_DIR VOCAB_DIR WORK_DIR

The given points are a lattice with one point per voxel (at 1 cm and at 2.5 mm), inside the
occupancy range: the dumped input voxel set (input_feats: the xyz of each voxel's point) must
hold exactly those rows, with as many voxels as points, and the answer's `points` counter must
be their count. A manifest with one point more than the multi-view capacity is refused at start
with the reason, and so is another alignment than the manifest's (--axis-align). Exits 77 (skip) when ../shared/data is absent.
"""
import json
import os
import re
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ENV = dict(os.environ, LTTNG_UST_REGISTER_TIMEOUT="0", OMP_NUM_THREADS="1")
CAPACITY = 100000  # the detector's default multi-view scene capacity (perception/frame_capacities.h)


def lattice():
    """40 x 40 x 4 points 3 cm apart, each strictly inside its own 1 cm and 2.5 mm voxel."""
    i = np.arange(40, dtype=np.float64)
    x, y, z = np.meshgrid(-0.6 + 0.03 * i + 0.004, -0.6 + 0.03 * i + 0.004, 0.3 + 0.03 * np.arange(4) + 0.004,
                          indexing="ij")
    return np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1).astype(np.float32)


def write_manifest(frames, out, points_file):
    subprocess.run([sys.executable, os.path.join(ROOT, "tools", "reference", "make_manifest.py"), "--source",
                    "frames:" + frames, "--out", out, "--every", "40", "--max-frames", "2", "--no-points"],
                   check=True, env=ENV, capture_output=True)
    path = os.path.join(out, "manifest.json")
    with open(path) as f:
        doc = json.load(f)
    doc["points"] = points_file
    with open(path, "w") as f:
        json.dump(doc, f)
    return path


def rows(a):
    """The rows of an N x 3 float32 array as a sorted list of byte strings (exact comparison)."""
    a = np.ascontiguousarray(a, dtype=np.float32)
    return sorted(r.tobytes() for r in a)


def run(embodied, args, out, dump):
    cmd = [embodied, "run", "--mode", "multiview", "--quiet", "--out", out, "--dump", dump] + args
    r = subprocess.run(cmd, env=ENV, capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        print(" ".join(cmd) + "\n" + r.stderr)
        return None
    with open(out) as f:
        return [json.loads(line) for line in f]


def check(name, answers, dump, given):
    if answers is None:
        return 1
    if len(answers) != 1:
        print(f"{name}: {len(answers)} answers, expected 1")
        return 1
    feats = np.load(os.path.join(dump, "input_feats.npy"))
    coords = np.load(os.path.join(dump, "input_coords.npy"))
    counters = answers[0]["counters"]
    got = set(rows(feats))
    want = set(rows(given))
    problems = []
    if len(coords) != len(given):
        problems.append(f"{len(coords)} input voxels, expected {len(given)}")
    if got != want:
        problems.append(f"{len(got & want)} of the {len(got)} voxels' points are given points ({len(want)} given)")
    if counters.get("points") != len(given):
        problems.append(f"counters.points {counters.get('points')}, expected {len(given)}")
    if problems:
        print(f"{name}: " + "; ".join(problems))
        return 1
    print(f"{name}: the network's {len(coords)} input voxels are exactly the {len(given)} given points")
    return 0


def main():
    embodied, det_model, occ_model, frames, vocab, work = sys.argv[1:7]
    if not os.path.isdir(frames):
        print(f"{frames}: absent, skipping")
        return 77
    os.makedirs(work, exist_ok=True)
    failures = 0
    with tempfile.TemporaryDirectory(dir=work) as tmp:
        given = lattice()
        np.save(os.path.join(tmp, "given.npy"), given)
        manifest = write_manifest(frames, os.path.join(tmp, "scene"), os.path.relpath(os.path.join(tmp, "given.npy"),
                                                                                      os.path.join(tmp, "scene")))
        source = "manifest:" + manifest
        d = os.path.join(tmp, "detect")
        failures += check("detect", run(embodied, ["--model", det_model, "--source", source], d + ".jsonl", d), d, given)
        d = os.path.join(tmp, "occupancy")
        failures += check("occupancy", run(embodied, ["--model", occ_model, "--task", "occupancy", "--source", source],
                                           d + ".jsonl", d), d, given)
        if os.path.isdir(vocab):
            ground_model = os.path.join(work, "tiny-grounding.epm")
            if not os.path.exists(ground_model):
                ckpt = os.path.join(work, "tiny-grounding.pth")
                subprocess.run([sys.executable, os.path.join(ROOT, "tools", "make_random_checkpoint.py"), "--kind",
                                "grounding", "--width", "tiny", "--seed", "5", "--out", ckpt], check=True, env=ENV,
                               stdout=subprocess.DEVNULL)
                subprocess.run([sys.executable, os.path.join(ROOT, "tools", "convert_checkpoint.py"), "--kind", "grounding",
                                "--checkpoint", ckpt, "--vocab", vocab, "--out", ground_model], check=True, env=ENV,
                               stdout=subprocess.DEVNULL)
            d = os.path.join(tmp, "ground")
            failures += check("ground", run(embodied, ["--model", ground_model, "--task", "ground", "--prompt", "the chair",
                                                       "--source", source], d + ".jsonl", d), d, given)
        else:
            print(f"{vocab}: absent, grounding not checked")

        # Another alignment than the manifest's would move the cameras away from the given points.
        r = subprocess.run([embodied, "run", "--mode", "multiview", "--quiet", "--model", det_model, "--source", source,
                            "--axis-align", "identity"], env=ENV, capture_output=True, text=True, timeout=600)
        lines = r.stderr.splitlines()
        if r.returncode != 1 or len(lines) != 1 or "its given points are in its own axis-aligned frame" not in lines[0]:
            print(f"--axis-align with given points: exit {r.returncode}, stderr:\n{r.stderr}")
            failures += 1
        else:
            print(f"--axis-align with given points: refused: {lines[0]}")

        # One point more than the capacity: refused at start, with the reason, before any view.
        too_many = np.zeros((CAPACITY + 1, 3), np.float32)
        np.save(os.path.join(tmp, "scene", "too_many.npy"), too_many)
        with open(manifest) as f:
            doc = json.load(f)
        doc["points"] = "too_many.npy"
        with open(manifest, "w") as f:
            json.dump(doc, f)
        r = subprocess.run([embodied, "run", "--mode", "multiview", "--quiet", "--model", det_model, "--source", source],
                           env=ENV, capture_output=True, text=True, timeout=600)
        reason = rf"^embodied run: the source's scene points: {CAPACITY + 1} given scene points exceed the multi-view " \
                 rf"capacity of {CAPACITY} points$"
        lines = r.stderr.splitlines()
        if r.returncode != 1 or len(lines) != 1 or not re.search(reason, lines[0]):
            print(f"too many scene points: exit {r.returncode}, stderr:\n{r.stderr}")
            failures += 1
        else:
            print(f"too many scene points: refused: {lines[0]}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
