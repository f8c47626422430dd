#!/usr/bin/env python3
"""The dry-run planning mode of `embodied run --task occupancy --plan`:
  - the full-size (official) model from its definition, fp32 and fp16 weight storage: planned
    without allocating (the ~3 GB of weights are never created), kernels split so that no
    binding exceeds the device's storage-buffer range, weights packed into several blocks
    under the allocation limit;
  - a small model file: the plan's device bytes equal those the predictor really allocates
    (`memory.device_bytes` of a one-frame run), so the plan mirrors create().

    check_occupancy_plan.py EMBODIED MICRO_MODEL
"""
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def plan(embodied, model, *extra):
    out = subprocess.run([embodied, "run", "--task", "occupancy", "--plan", "--model", model] + list(extra),
                         check=True, capture_output=True, text=True, env=ENV).stdout
    print(out)
    p = {}
    for line in out.splitlines():
        m = re.match(r"\s+(weights|activations|state|staging|total)\s+(\d+)\s+[\d.]+(?:\s+(\d+))?", line)
        if m:
            p[m.group(1)] = int(m.group(2))
            if m.group(3):
                p[m.group(1) + "_blocks"] = int(m.group(3))
        m = re.match(r"\s+limits: (\d+) MiB per allocation, (\d+) MiB per storage binding", line)
        if m:
            p["max_allocation"], p["max_binding"] = int(m.group(1)) << 20, int(m.group(2)) << 20
        m = re.search(r"bindings \(largest ([\d.]+) MiB\)", line)
        if m:
            p["largest_binding"] = float(m.group(1)) * (1 << 20)
        m = re.match(r"\s+weights 3D neck\s+([\d.]+) MiB", line)
        if m:
            p["neck_mib"] = float(m.group(1))
    return p


ENV = dict(os.environ, EP_VK_DEVICE=os.environ.get("EP_VK_DEVICE", "llvmpipe"), LTTNG_UST_REGISTER_TIMEOUT="0")


def main():
    embodied, micro = sys.argv[1], sys.argv[2]
    failures = []
    definition = "definition:" + os.path.join(ROOT, "models", "occupancy.json")
    full = plan(embodied, definition)
    half = plan(embodied, definition, "--fp16-weights")
    if not full.get("weights", 0) > 2.7e9:
        failures.append(f"official fp32 weights {full.get('weights')} bytes, expected about 2.9 GB")
    if not 0.45 < half["neck_mib"] / full["neck_mib"] < 0.55:
        failures.append(f"fp16 neck {half['neck_mib']} MiB against fp32 {full['neck_mib']} MiB")
    for name, p in (("fp32", full), ("fp16", half)):
        if p["largest_binding"] > p["max_binding"]:
            failures.append(f"{name}: a binding of {p['largest_binding']:.0f} bytes exceeds {p['max_binding']}")
        if p["weights"] > p["max_allocation"] and p["weights_blocks"] < 2:
            failures.append(f"{name}: {p['weights']} bytes of weights in {p['weights_blocks']} block")
    if os.path.exists(micro):
        small = plan(embodied, micro, "--window", "3")
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "run.jsonl")
            subprocess.run([embodied, "run", "--task", "occupancy", "--model", micro, "--source", "synthetic:?frames=1",
                            "--window", "3", "--out", out, "--quiet"], check=True, env=ENV)
            device = json.loads(open(out).readline())["memory"]["device_bytes"]
        if device != small["total"]:
            failures.append(f"micro model: planned {small['total']} device bytes, created {device}")
        else:
            print(f"micro model: planned and created device bytes agree ({device})")
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
