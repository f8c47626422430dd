#!/usr/bin/python3
"""Side-by-side table of bench_encoders (the runtime) and tools/reference/bench_encoders.py.

  compare_encoders.py RUNTIME.json REFERENCE.json [--blocks]

GFLOP/s = 2 x multiply-accumulates / time. Dense MACs come from the layer shapes (runtime),
sparse MACs from the reference's kernel maps on the same voxels (identical coordinate sets).
"""
import json
import sys


def main() -> int:
    ours = json.load(open(sys.argv[1]))
    ref = json.load(open(sys.argv[2]))
    blocks = "--blocks" in sys.argv
    refs = {r["name"]: r for r in ref["runs"]}
    peak = ours.get("fma_peak_gflops", 0)
    print(f"device: {ours.get('device')}, FMA peak {peak:.1f} GFLOP/s; reference: PyTorch on the CPU, "
          f"{ref.get('threads')} thread(s); medians of {ours.get('repeat')} / {ref.get('repeat')} runs\n")
    print("| network | runtime ms | runtime GFLOP/s | % of peak | reference ms | reference GFLOP/s | runtime / reference |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    rows = []
    for r in ours["runs"]:
        name = r["name"]
        rr = refs.get(name, {})
        macs = r.get("total_macs") or rr.get("total_macs") or 0
        layer_macs = r.get("macs") or rr.get("macs") or {}
        g = 2e-6 * macs / r["total_ms"] if macs else float("nan")
        rg = 2e-6 * macs / rr["total_ms"] if macs and rr else float("nan")
        ratio = r["total_ms"] / rr["total_ms"] if rr else float("nan")
        print(f"| {name} | {r['total_ms']:.1f} | {g:.1f} | {100 * g / peak if peak else 0:.0f}% | "
              f"{rr.get('total_ms', float('nan')):.1f} | {rg:.1f} | {ratio:.2f} |")
        rows.append((name, r, rr, layer_macs))
    if not blocks:
        return 0
    for name, r, rr, layer_macs in rows:
        print(f"\n{name}\n")
        print("| block | runtime ms | runtime GFLOP/s | reference ms | reference GFLOP/s |")
        print("|---|---:|---:|---:|---:|")
        for b, ms in r["layers_ms"].items():
            m = layer_macs.get(b, 0)
            rms = rr.get("layers_ms", {}).get(b)
            g = f"{2e-6 * m / ms:.1f}" if m and ms else ""
            rg = f"{2e-6 * m / rms:.1f}" if m and rms else ""
            rs = f"{rms:.2f}" if rms is not None else ""
            print(f"| {b} | {ms:.2f} | {g} | {rs} | {rg} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
