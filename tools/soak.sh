#!/usr/bin/env bash
# Soak run (outside CI): N synthetic frames (default 10 000) through the loop (`embodied bench`:
# capture thread, queue, continuous detector) at tiny widths, a small image and a small points
# budget; then checks that the resident set stays flat within 1% after the first 10% of the
# frames and that the project made no heap allocation or Vulkan creation after start-up.
#   tools/soak.sh [build-dir] [frames] [extra embodied bench options...]
# Writes build-dir/soak/{report.json,frames.jsonl,summary.txt}. Exit 0 when both hold.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
frames=${2:-10000}
shift $(( $# >= 2 ? 2 : $# ))
out="$build/soak"
mkdir -p "$out"
export LTTNG_UST_REGISTER_TIMEOUT=0
export EP_VK_DEVICE=${EP_VK_DEVICE:-llvmpipe}
start=$(date +%s)
"$build/tools/embodied" bench --json --frames "$frames" --cache-dir "$out/cache" \
  --source "synthetic:?width=160&height=120&frames=$frames" --points 500 --voxels 60000 --window 8 \
  --prune-budget 2000 --per-frame "$out/frames.jsonl" "$@" > "$out/report.json"
end=$(date +%s)
/usr/bin/python3 - "$out/report.json" "$out/frames.jsonl" "$((end - start))" <<'PY' | tee "$out/summary.txt"
import json, sys
report = json.load(open(sys.argv[1]))
rows = [json.loads(l) for l in open(sys.argv[2])]
wall = int(sys.argv[3])
rss = [r["rss_bytes"] for r in rows if r.get("rss_bytes")]
settled = rss[len(rss) // 10:]
lo, hi = min(settled), max(settled)
growth = (hi - lo) / lo
alloc = report["allocations_after_startup"]
lat = report["latency_ms"]["total"]
print(f"soak: {report['frames']} frames in {wall} s on {report['device']}, {report['refused_frames']} refused")
print(f"  latency per frame: median {lat['median']:.1f} ms, p95 {lat['p95']:.1f} ms; voxels at the end {report['voxels']}")
print(f"  RSS after the first frame {rss[0] / 2**20:.1f} MiB; over frames {len(rss) // 10}..{len(rss) - 1}: "
      f"{lo / 2**20:.2f} .. {hi / 2**20:.2f} MiB ({100 * growth:.3f}% spread); peak {report['host_rss_bytes']['peak'] / 2**20:.1f} MiB")
print(f"  RSS at frames 1, 10%, 50%, end: " + ", ".join(f"{rss[i] / 2**20:.2f}" for i in (0, len(rss) // 10, len(rss) // 2, -1)) + " MiB")
print(f"  allocations after start-up: heap {alloc['heap']}, Vulkan {alloc['vulkan']}; "
      f"driver allocations per frame {report['driver_allocations_per_frame']:.1f}")
ok = growth <= 0.01 and alloc["heap"] == 0 and alloc["vulkan"] == 0 and report["refused_frames"] == 0
print("  PASS" if ok else "  FAIL")
sys.exit(0 if ok else 1)
PY
