#!/usr/bin/env bash
# The main job on a machine without cameras or data: a generated RGB-D room sequence (the
# synthetic: source renders it with known poses) through the continuous 3D detector with a
# seeded random tiny model in the official checkpoint layout. Prints what the output means and
# where the pictures of the last answer are (its boxes over the image, and the map from above).
#   tools/demo.sh [build-dir] [frames]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
frames=${2:-20}
demo="$build/demo"
rm -rf "$demo/overlay" "$demo/map"
mkdir -p "$demo"
if [ ! -f "$demo/tiny-detection.epm" ]; then
  /usr/bin/python3 tools/make_random_checkpoint.py --kind detection --width tiny --seed 1 --out "$demo/tiny-detection.pth" > /dev/null
  /usr/bin/python3 tools/convert_checkpoint.py --kind detection --checkpoint "$demo/tiny-detection.pth" --out "$demo/tiny-detection.epm" > /dev/null
fi
export LTTNG_UST_REGISTER_TIMEOUT=0
"$build/tools/embodied" run --model "$demo/tiny-detection.epm" --source "synthetic:?frames=$frames" --task detect \
  --mode continuous --out "$demo/answers.jsonl" --overlay "$demo/overlay" --top-down "$demo/map"
/usr/bin/python3 - "$demo/answers.jsonl" "$demo" <<'PY'
import json, os, sys
lines = [json.loads(l) for l in open(sys.argv[1])]
last = lines[-1]
print()
print(f"{len(lines)} answers in {sys.argv[1]}, one JSON object per frame (the continuous detector).")
print(f"Each lists 9-DoF boxes (centre, size, ZXY Euler angles) in the room's axis-aligned frame,")
print(f"with a class of the model and a score; latency_ms per stage, memory and counters.")
print(f"The model is a seeded random one in the official layout, so the boxes are not meaningful")
print(f"objects: convert an official EmbodiedScan checkpoint with tools/convert_checkpoint.py for that.")
top = sorted(last["boxes"], key=lambda b: -b["score"])[:3]
print(f"Last frame {last['frame']}: {len(last['boxes'])} boxes; best:")
for b in top:
    c = ", ".join(f"{v:.2f}" for v in b["center"])
    s = ", ".join(f"{v:.2f}" for v in b["size"])
    print(f"  {b['label']:<16} score {b['score']:.3f}  centre ({c}) m  size ({s}) m")
lat = last["latency_ms"]
print("latency (ms): " + ", ".join(f"{k} {v:.0f}" for k, v in lat.items()))
print(f"device memory {last['memory']['device_bytes'] / 2**20:.0f} MiB, host arena {last['memory']['host_bytes'] / 2**20:.0f} MiB")
name = f"frame_{last['frame']:06d}.png"
print("Pictures of every answer; the last one's:")
print(f"  {os.path.join(sys.argv[2], 'overlay', name)}  its boxes drawn over the camera image")
print(f"  {os.path.join(sys.argv[2], 'map', name)}  the map from above: voxel points and box footprints")
PY
