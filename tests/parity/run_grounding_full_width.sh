#!/usr/bin/env bash
# Grounding parity at the official widths (outside CI: ~1 GB of files, minutes on lavapipe): a
# seeded random checkpoint at full width, its model file with the roberta-base vocabulary, the
# PyTorch reference's answers on 3 redkitchen views for the fixture's prompts, then
# `embodied run --task ground` on the same views against them (check_grounding_run.py).
#   tests/parity/run_grounding_full_width.sh [build-dir] [work-dir]
set -euo pipefail
cd "$(dirname "$0")/../.."
build=${1:-build}
work=${2:-$build/grounding_full_width}
data=../shared/data
mkdir -p "$work"
/usr/bin/python3 tools/make_random_checkpoint.py --kind grounding --width full --seed 1 --out "$work/tiny.pth"
/usr/bin/python3 tools/convert_checkpoint.py --kind grounding --checkpoint "$work/tiny.pth" \
  --vocab "$data/roberta-base" --out "$work/tiny.epm"
mapfile -t prompts < <(/usr/bin/python3 -c '
import sys
sys.path.insert(0, "tests/parity")
import make_grounding_fixture as m
print("\n".join(m.PROMPTS))')
printf '%s\n' "${prompts[@]}" > "$work/prompts.txt"
args=()
for p in "${prompts[@]}"; do args+=(--prompt "$p"); done
/usr/bin/python3 tools/reference/ground.py --checkpoint "$work/tiny.pth" --vocab "$data/roberta-base" \
  --source "frames:$data/7scenes-redkitchen" --mode multiview --every 20 --max-frames 3 \
  --out "$work/reference.jsonl" "${args[@]}"
EP_VK_FENCE_TIMEOUT_S=${EP_VK_FENCE_TIMEOUT_S:-3000} /usr/bin/python3 tests/parity/check_grounding_run.py \
  "$build/tools/embodied" "$work"
