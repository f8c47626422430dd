#!/usr/bin/env bash
# Full-width reference run on 10 views of 7scenes-redkitchen (every 10th of the first 100),
# multi-view mode, with every tensor dumped. Usage:
#   tools/reference/run_full_redkitchen.sh [OUTDIR] [extra detect.py options, e.g. --threads 2]
# The checkpoint is tools/make_random_checkpoint.py's full-width detection, seed 0.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
out="${1:-$root/build/reference-full-redkitchen}"
shift || true
data="$root/../shared/data/7scenes-redkitchen"
[ -d "$data" ] || { echo "run_full_redkitchen: $data not found" >&2; exit 77; }
py=/usr/bin/python3
mkdir -p "$out"
ckpt="$out/detection_full_seed0.pth"
gen="$root/tools/make_random_checkpoint.py"
if [ ! -f "$ckpt" ] || [ "$gen" -nt "$ckpt" ] || [ "$root/tools/model_defs.py" -nt "$ckpt" ]; then
  $py "$gen" --kind detection --width full --seed 0 --out "$ckpt"
fi
rm -rf "$out/dump"
SECONDS=0
$py "$here/detect.py" --checkpoint "$ckpt" --source "frames:$data" --mode multiview \
  --every 10 --max-frames 10 --dump "$out/dump" --out "$out/boxes.jsonl" "$@"
echo "run_full_redkitchen: ${SECONDS} s wall; dump in $out/dump, answer in $out/boxes.jsonl"
$py "$here/dump_stats.py" "$out/dump"
