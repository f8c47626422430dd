#!/usr/bin/python3
"""Runs `embodied bench ARGS...` and checks its --json report: the documented keys, positive
sizes, and no allocation by the project after start-up; with --reference, the reference's
answers beside ours. With --task occupancy: the per-answer total, and with --reference the same
grid as the reference's last answer; with --task ground: the per-prompt total and the scene
state's time, and with --reference each prompt's ids, top box and score as the reference's.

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

    task = sys.argv[sys.argv.index("--task") + 1] if "--task" in sys.argv else "detect"
    positive = lambda v: isinstance(v, (int, float)) and v > 0  # noqa: E731
    need("task", lambda v: v == task, task)
    lat = need("latency_ms", lambda v: isinstance(v, dict) and v, "per-stage latencies")
    stages = {"detect": ("image", "backbone3d", "head"), "occupancy": ("image", "backbone3d", "neck", "head"),
              "ground": ("scene_state", "text_encoder", "decoder")}[task]
    need("latency_ms.total.median", positive, "positive")
    need("latency_ms.total.p95", positive, "positive")
    for stage in stages:
        need(f"latency_ms.{stage}.median")
        need(f"latency_ms.{stage}.p95")
    for stage, v in (lat or {}).items():
        if isinstance(v, dict) and v.get("p95", 0) < v.get("median", 0):
            errors.append(f"latency_ms.{stage}: p95 below the median")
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
    prompts = [sys.argv[i + 1] for i, a in enumerate(sys.argv) if a == "--prompt"]
    if task == "ground":
        need("prompts", lambda v: isinstance(v, list) and len(v) == len(prompts), f"{len(prompts)} prompts")
        need("latency_ms.total.samples", lambda v: v == len(prompts) * (r.get("frames", 0) - 1),
             "one per prompt and scene state after the first")
    if task == "occupancy":
        need("latency_ms.total.samples", lambda v: v == r.get("frames", 0) - 1, "one per answer after the first")
    if "--reference" in sys.argv:
        # The PyTorch reference on the same frames: as many answers, and the same answer at the end.
        need("reference.answers", lambda v: v == r.get("frames"), "one answer per frame")
        need("reference.wall_s", positive, "positive")
        need("reference.latency_ms", lambda v: isinstance(v, dict) and v, "per-stage latencies")
        need("reference.latency_ms.total.median", positive, "positive")
        if task == "detect":
            need("reference.boxes_last_answer", lambda v: v == r.get("boxes_last_answer"),
                 f"the {r.get('boxes_last_answer')} boxes of our last answer")
        if task == "occupancy":
            need("reference.occupied_cells_last_answer", lambda v: v == r.get("occupied_cells_last_answer"),
                 f"the {r.get('occupied_cells_last_answer')} occupied cells of our last answer")
            # As tests/parity/check_occupancy_run.py: at least 99.9 % of the cells with its label.
            need("reference.cells_agree_last_answer", lambda v: isinstance(v, (int, float)) and v >= 0.999,
                 ">= 0.999 of the cells with the reference's label")
        if task == "ground":
            need("reference.latency_ms.scene_state.median", positive, "positive")
            ours, ref = r.get("prompts") or [], r.get("reference", {}).get("prompts") or []
            if len(ours) != len(ref):
                errors.append(f"prompts: ours {len(ours)}, the reference's {len(ref)}")
            # As tests/parity/check_grounding_run.py: the same ids, top box within 1e-3, score within 1e-4.
            for i, (a, b) in enumerate(zip(ours, ref)):
                if a["tokens"] != b["tokens"]:
                    errors.append(f"prompt {i}: ids {a['tokens']} against the reference's {b['tokens']}")
                if a["box"] is None or b["box"] is None:
                    errors.append(f"prompt {i}: no box (ours {a['box']}, the reference's {b['box']})")
                    continue
                dbox = max(abs(x - y) for x, y in zip(a["box"], b["box"]))
                dscore = abs(a["score"] - b["score"])
                print(f"prompt {i}: top box max |diff| {dbox:.2e}, score {a['score']:.6f} vs {b['score']:.6f}")
                if len(a["box"]) != 9 or dbox >= 1e-3 or dscore >= 1e-4:
                    errors.append(f"prompt {i}: top box max |diff| {dbox:.2e}, score |diff| {dscore:.2e}")
    fp16 = "--fp16-weights" in sys.argv
    need("fp16_weights", lambda v: v is fp16, str(fp16).lower())
    if fp16:
        # The halves reach the network: the same command without the flag plans more weight bytes.
        fp32 = subprocess.run([a for a in cmd if a != "--fp16-weights"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, timeout=550)
        full = json.loads(fp32.stdout.strip().splitlines()[-1]) if fp32.returncode == 0 else {}
        w16, w32 = r.get("device_bytes", {}).get("weights", 0), full.get("device_bytes", {}).get("weights", 0)
        print(f"weights: {w16} bytes as halves, {w32} as fp32")
        if not 0 < w16 < w32:
            errors.append(f"device_bytes.weights: {w16} with --fp16-weights, {w32} without")
    if r.get("host_rss_bytes", {}).get("peak", 0) < r.get("host_rss_bytes", {}).get("steady", 0):
        errors.append("host_rss_bytes: steady above the peak")
    for e in errors:
        print("FAIL:", e)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
