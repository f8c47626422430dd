#!/usr/bin/python3
"""Occupancy on lavapipe: per-frame latency by stage for the continuous predictor with fp32 and
fp16 weight storage, the incremental image volume against recomputing it from every window
view, and the PyTorch reference on the same frames in the same run; then the device memory plan
by category (the dry-run planner, fp32 and fp16).

    bench/occupancy_bench.py [--width tiny|full] [--frames N] [--every K] [--window W]
        [--source frames:DIR] [--embodied build/tools/embodied] [--work DIR] [--skip-reference]
        [--runs fp32,fp16,recompute]

A seeded random checkpoint of the chosen width is generated and converted under --work (a
fresh temporary folder by default; the full width is a ~3 GB file, keep it out of the
repository). Figures are medians over the answers after the first (pipeline compilation and
first-touch costs land in the first). The full width needs ~4 GB of device memory (lavapipe:
host memory) in fp32 and ~2.7 GB in fp16, and some minutes per frame on a CPU.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PY = "/usr/bin/python3"


def run(cmd, **kw):
    print("+", " ".join(cmd), file=sys.stderr, flush=True)
    return subprocess.run(cmd, check=True, **kw)


def medians(path):
    lines = [json.loads(l) for l in open(path)]
    body = lines[1:] if len(lines) > 1 else lines
    stages = {}
    for l in body:
        for k, v in l["latency_ms"].items():
            stages.setdefault(k, []).append(float(v))
    return {k: statistics.median(v) for k, v in stages.items()}, len(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--width", choices=("tiny", "full"), default="tiny")
    ap.add_argument("--frames", type=int, default=6)
    ap.add_argument("--every", type=int, default=10)
    ap.add_argument("--window", type=int, default=3)
    ap.add_argument("--source", default="frames:" + os.path.join(os.path.dirname(ROOT), "shared", "data",
                                                                  "7scenes-redkitchen"))
    ap.add_argument("--embodied", default=os.path.join(ROOT, "build", "tools", "embodied"))
    ap.add_argument("--work", help="folder for the checkpoint, model file and outputs (default: a new temporary one)")
    ap.add_argument("--skip-reference", action="store_true")
    ap.add_argument("--runs", default="fp32,fp16,recompute", help="runtime configurations (fp32, fp16, recompute)")
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1, help="torch threads of the reference")
    args = ap.parse_args()
    work = args.work or tempfile.mkdtemp(prefix="occ-bench-")
    os.makedirs(work, exist_ok=True)
    ckpt, model = os.path.join(work, f"occ_{args.width}.pth"), os.path.join(work, f"occ_{args.width}.epm")
    if not os.path.exists(model):
        run([PY, os.path.join(ROOT, "tools", "make_random_checkpoint.py"), "--kind", "occupancy", "--width", args.width,
             "--seed", "3", "--out", ckpt])
        run([PY, os.path.join(ROOT, "tools", "convert_checkpoint.py"), "--kind", "occupancy", "--checkpoint", ckpt,
             "--out", model])
    env = dict(os.environ, EP_VK_DEVICE=os.environ.get("EP_VK_DEVICE", "llvmpipe"), LTTNG_UST_REGISTER_TIMEOUT="0")
    common = ["run", "--task", "occupancy", "--model", model, "--source", args.source, "--mode", "continuous",
              "--every", str(args.every), "--max-frames", str(args.frames), "--window", str(args.window), "--quiet"]
    configs = {"fp32": ("fp32", []), "fp16": ("fp16 storage", ["--fp16-weights"]),
               "recompute": ("fp32, volume recomputed", ["--recompute-volume"])}
    results = []
    for name, extra in (configs[c] for c in args.runs.split(",") if c):
        out = os.path.join(work, re.sub(r"\W+", "_", name) + ".jsonl")
        t0 = time.perf_counter()
        run([args.embodied] + common + extra + ["--out", out], env=env)
        wall = time.perf_counter() - t0
        m, n = medians(out)
        results.append((name, m, n, wall))
    if not args.skip_reference:
        out = os.path.join(work, "reference.jsonl")
        t0 = time.perf_counter()
        run([PY, os.path.join(ROOT, "tools", "reference", "occupancy.py"), "--checkpoint", ckpt, "--source", args.source,
             "--mode", "continuous", "--every", str(args.every), "--max-frames", str(args.frames), "--window",
             str(args.window), "--threads", str(args.threads), "--out", out])
        wall = time.perf_counter() - t0
        m, n = medians(out)
        results.append((f"PyTorch reference ({args.threads} threads)", m, n, wall))

    device = subprocess.run(["sh", "-c", "vulkaninfo --summary 2>/dev/null | grep deviceName | head -n 1"],
                            capture_output=True, text=True).stdout.strip().split("=")[-1].strip()
    print(f"\n## Occupancy, {args.width} width, continuous, {args.frames} frames (every {args.every}), "
          f"{args.window}-view window; {device or 'lavapipe'}; ms, median over answers 2..N\n")
    stages = []
    for _, m, _, _ in results:
        stages += [k for k in m if k not in stages]
    print("| stage | " + " | ".join(r[0] for r in results) + " |")
    print("|---|" + "---:|" * len(results))
    for s in stages:
        print(f"| {s} | " + " | ".join(f"{r[1][s]:.1f}" if s in r[1] else "" for r in results) + " |")
    print("| answers, process wall s | " + " | ".join(f"{r[2]}, {r[3]:.1f}" for r in results) + " |")

    print("\nDevice memory plan (dry run, no allocation):\n")
    for flag in ([], ["--fp16-weights"]):
        plan = subprocess.run([args.embodied, "run", "--task", "occupancy", "--plan", "--model", model,
                               "--window", str(args.window)] + flag, capture_output=True, text=True, env=env).stdout
        print("```\n" + plan.rstrip() + "\n```")
    print(f"\nwork folder: {work}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
