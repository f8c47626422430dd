#!/usr/bin/env bash
# Builds the libFuzzer targets with clang and runs each for a bounded time or a number of
# executions (whichever ends first), printing each target's executions and any finding.
#   tools/run_fuzzers.sh [seconds-per-target] [executions-per-target]   (default 60 s, no limit)
# A finding leaves its input as build-fuzz/findings/<target>/crash-*: make it a regression test.
set -euo pipefail
cd "$(dirname "$0")/.."
secs=${1:-60}
runs=${2:--1}
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DEP_BUILD_FUZZ=ON -DEP_BUILD_BENCH=OFF \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DEP_SANITIZE=OFF > /dev/null
mapfile -t targets < <(ninja -C build-fuzz -t targets all | sed -n 's/^\(fuzz_[a-z0-9_]*\): .*/\1/p' | sort -u)
ninja -C build-fuzz "${targets[@]}"
mkdir -p build-fuzz/corpus
for t in "${targets[@]}"; do
  exe=$(find build-fuzz -type f -name "$t" -perm -u+x | head -n 1)
  mkdir -p "build-fuzz/corpus/$t"
  # A target may ship a seed generator, tests/fuzz/<target>.seeds.py OUT_DIR (read-only seeds).
  seeds=()
  if [ -f "tests/fuzz/$t.seeds.py" ]; then
    /usr/bin/python3 "tests/fuzz/$t.seeds.py" "build-fuzz/seeds/$t"
    seeds=("build-fuzz/seeds/$t")
  fi
  mkdir -p "build-fuzz/findings/$t"
  echo "== $t for ${secs}s or $runs executions"
  start=$(date +%s)
  "$exe" -max_total_time="$secs" -runs="$runs" -print_final_stats=1 -artifact_prefix="build-fuzz/findings/$t/" \
    "build-fuzz/corpus/$t" "${seeds[@]}" 2>&1 | grep -E "stat::number_of_executed_units|ERROR|SUMMARY" || true
  echo "   $(( $(date +%s) - start )) s; findings: $(ls "build-fuzz/findings/$t" | wc -l)"
done
