#!/usr/bin/python3
"""Runs `embodied bench ARGS...` and checks its --json report: the documented keys, positive
sizes, and no allocation by the project after start-up; with --reference, the reference's
answers beside ours.

  check_bench_json.py EMBODIED ARGS...

Exit 77 (skipped) when python3-torch, which makes the default model, is missing.
"""
import json
import subprocess
import sys


def main() -> int:
    try:
        import torch  # noqa: F401  (the default model is generated with it)
    except ImportError:
        print("python3-torch is missing: the default model cannot be generated")
        return 77
    cmd = sys.argv[1:2] + ["bench"] + sys.argv[2:]
    run = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, timeout=550)
    sys.stderr.write(run.stderr[-4000:])
    if run.returncode != 0:
        print(f"{' '.join(cmd)} exited with {run.returncode}")
        return 1
    lines = [l for l in run.stdout.splitlines() if l.strip()]
    if len(lines) != 1:
        print(f"expected one JSON line on stdout, got {len(lines)}:\n{run.stdout[:2000]}")
        return 1
    r = json.loads(lines[0])
    print(json.dumps(r, indent=1))
    errors = []

    def need(path, check=lambda v: isinstance(v, (int, float)) and v >= 0, what="a non-negative number"):
        v = r
        for k in path.split("."):
            if not isinstance(v, dict) or k not in v:
                errors.append(f"missing key {path}")
                return None
            v = v[k]
        if not check(v):
            errors.append(f"{path} = {v!r}: expected {what}")
        return v

    lat = need("latency_ms", lambda v: isinstance(v, dict) and v, "per-stage latencies")
    for stage in ("total", "image", "backbone3d", "head"):
        need(f"latency_ms.{stage}.median")
        need(f"latency_ms.{stage}.p95")
    for stage, v in (lat or {}).items():
        if isinstance(v, dict) and v.get("p95", 0) < v.get("median", 0):
            errors.append(f"latency_ms.{stage}: p95 below the median")
    positive = lambda v: isinstance(v, (int, float)) and v > 0  # noqa: E731
    need("host_rss_bytes.peak", positive, "positive")
    need("host_rss_bytes.steady", positive, "positive")
    for c in ("weights", "activations", "state", "staging"):
        need(f"device_bytes.{c}", positive, "positive")
    need("binary_bytes", positive, "positive")
    need("allocations_after_startup.heap", lambda v: v == 0, "0")
    need("allocations_after_startup.vulkan", lambda v: v == 0, "0")
    need("allocations_after_startup.heap_hooks_installed", lambda v: v is True, "true")
    need("driver_allocations_per_frame")
    need("frames", lambda v: v == 3, "3")
    if "--reference" in sys.argv:
        # The PyTorch reference on the same frames: as many answers, and the same boxes at the end.
        need("reference.answers", lambda v: v == r.get("frames"), "one answer per frame")
        need("reference.wall_s", positive, "positive")
        need("reference.latency_ms", lambda v: isinstance(v, dict) and v, "per-stage latencies")
        need("reference.boxes_last_answer", lambda v: v == r.get("boxes_last_answer"),
             f"the {r.get('boxes_last_answer')} boxes of our last answer")
    if r.get("host_rss_bytes", {}).get("peak", 0) < r.get("host_rss_bytes", {}).get("steady", 0):
        errors.append("host_rss_bytes: steady above the peak")
    for e in errors:
        print("FAIL:", e)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
