#!/usr/bin/env bash
# The encoders on the device (bench_encoders; lavapipe unless EP_VK_DEVICE says otherwise) next
# to the PyTorch reference on the CPU (tools/reference/bench_encoders.py), in one command:
# ResNet50 base 16 and 64 at 224 and 480, MinkResNet34 on the same ~100 000 real voxels of
# 7scenes-redkitchen; per block and total time and GFLOP/s, side by side.
#   bench/run_encoders.sh [build-dir] [out-dir] [--repeat R] [--voxels N] [--threads T]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
out=${2:-$build/bench-encoders}
shift $(( $# >= 2 ? 2 : $# ))
repeat=3 voxels=100000 threads=$(nproc)
while [ $# -gt 0 ]; do
  case "$1" in
    --repeat) repeat=$2; shift 2 ;;
    --voxels) voxels=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
mkdir -p "$out"
export LTTNG_UST_REGISTER_TIMEOUT=0
echo "== PyTorch reference on the CPU ($threads threads)"
/usr/bin/python3 tools/reference/bench_encoders.py --threads "$threads" --repeat "$repeat" --voxels "$voxels" \
  --json "$out/reference.json" --dump-voxels "$out/voxels.npy"
echo "== runtime on ${EP_VK_DEVICE:=llvmpipe}"
EP_VK_DEVICE=$EP_VK_DEVICE "$build/bench/bench_encoders" --repeat "$repeat" --voxels "$out/voxels.npy" --json "$out/runtime.json"
echo "== side by side"
/usr/bin/python3 bench/compare_encoders.py "$out/runtime.json" "$out/reference.json" --blocks | tee "$out/table.md"
