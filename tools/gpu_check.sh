#!/usr/bin/env bash
# One pass over a GPU machine: build, the op parity suite on the GPU (its own kernel profile,
# then the `cpu` profile's variants forced), the op and encoder benchmarks, and a summary of the
# figures. Meant to finish in under 8 minutes on a recent GPU; every step has its own time limit
# and a failed step does not stop the next ones.
#   tools/gpu_check.sh [build-dir]            (default: build-gpu)
# Environment: EP_VK_DEVICE picks the device (default: the best one, a GPU when present);
# GPU_CHECK_NO_BUILD=1 uses the binaries already in build-dir; GPU_CHECK_TESTS overrides the
# gtest filter of the parity suite (default: every op test); GPU_CHECK_QUICK=1 shortens the
# benchmarks (for trying the script on lavapipe).
# Exit status: 0 when the parity suite passed under both profiles, 1 otherwise.
set -uo pipefail
cd "$(dirname "$0")/.."
build=${1:-build-gpu}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
status=0
start=$(date +%s)
elapsed() { echo $(( $(date +%s) - start )); }
step() { echo; echo "== $* ($(elapsed) s)"; }

step "device"
if command -v vulkaninfo > /dev/null; then
  vulkaninfo --summary 2> /dev/null | grep -E "deviceName|driverName|driverInfo|apiVersion" | sed 's/^/  /'
else
  echo "  vulkaninfo not installed (the benchmarks print the device they use)"
fi
command -v nvidia-smi > /dev/null && nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader | sed 's/^/  /'

targets=(test_ops bench_conv2d bench_matmul bench_sparse_conv bench_encoders)
if [[ "${GPU_CHECK_NO_BUILD:-0}" != 1 ]]; then
  step "build (${targets[*]})"
  missing=()
  for tool in cmake ninja glslangValidator; do command -v $tool > /dev/null || missing+=($tool); done
  if (( ${#missing[@]} )); then
    echo "  missing: ${missing[*]} (tools/install_deps.sh installs them); trying with what is in $build"
  else
    if [[ ! -f "$build/build.ninja" ]]; then
      timeout 120 cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release > "$out/configure.log" 2>&1 ||
        { echo "  configure failed:"; tail -20 "$out/configure.log"; }
    fi
    timeout 300 cmake --build "$build" -j"$(nproc)" --target "${targets[@]}" > "$out/build.log" 2>&1 ||
      { echo "  build failed or timed out:"; grep -E "error|FAILED" "$out/build.log" | head -20; }
  fi
fi
for t in "${targets[@]}"; do
  [[ -x $(find "$build" -name "$t" -type f 2> /dev/null | head -n 1) ]] || echo "  not built: $t"
done
bin() { find "$build" -name "$1" -type f 2> /dev/null | head -n 1; }

filter=${GPU_CHECK_TESTS:-*}
for profile in auto cpu; do
  step "op parity suite, kernel profile '$profile' (filter $filter)"
  test_ops=$(bin test_ops)
  if [[ -z "$test_ops" ]]; then echo "  no test_ops"; status=1; continue; fi
  EP_KERNEL_PROFILE=$profile EP_SOURCE_DIR=$PWD timeout 150 "$test_ops" --gtest_filter="$filter" --gtest_brief=1 \
    > "$out/tests_$profile.log" 2>&1
  rc=$?
  grep -E "kernel profile|vulkan device" "$out/tests_$profile.log" | head -2 | sed 's/^/  /'
  grep -E "^\[  (PASSED|FAILED|SKIPPED) |tests? from .* ran|FAILED  \]" "$out/tests_$profile.log" | head -30 | sed 's/^/  /'
  if (( rc != 0 )); then
    echo "  exit status $rc$( (( rc == 124 )) && echo ' (timed out)')"
    status=1
  fi
done

min_time=0.3
[[ "${GPU_CHECK_QUICK:-0}" == 1 ]] && min_time=0.05
run_bench() {  # title, time limit, binary, arguments...
  local title=$1 limit=$2 b log rc
  b=$(bin "$3")
  log="$out/$3.log"
  shift 3
  step "$title"
  if [[ -z "$b" ]]; then echo "  not built"; return; fi
  timeout "$limit" "$b" "$@" > "$log" 2>&1
  rc=$?
  (( rc != 0 )) && echo "  exit status $rc$( (( rc == 124 )) && echo ' (timed out)')"
  grep -E "device|FMA peak|GFLOP|ms total|resnet|^  [a-z]" "$log" | grep -v "^Running\|^Run on\|^\*\*\*" | head -60 |
    sed -E 's#/min_time:[0-9.]+(/(real|manual)_time)?##; s/^/  /'
}
quick_filter() { [[ "${GPU_CHECK_QUICK:-0}" == 1 ]] && echo "$1" || echo "$2"; }
run_bench "conv2d (ResNet-50 shapes at 480)" 120 bench_conv2d --benchmark_min_time=$min_time \
  --benchmark_filter="$(quick_filter 'l3_3x3.*tile0x0/texel' 'tile0x0/texel')"
run_bench "matmul (RoBERTa / decoder shapes)" 90 bench_matmul --benchmark_min_time=$min_time \
  --benchmark_filter="$(quick_filter 'BM_Matmul/256/256/2048/0/0' '^BM_Matmul/')"
run_bench "sparse conv (MinkResNet34 / head shapes)" 90 bench_sparse_conv --benchmark_min_time=$min_time \
  --benchmark_filter="$(quick_filter 'stage4.*tile0x0/texel' 'tile0x0/texel')"
run_bench "encoders (ResNet-50 base 16 / 64)" 120 bench_encoders --only resnet --repeat "$(quick_filter 1 5)"

step "done: parity $( (( status == 0 )) && echo passed || echo FAILED ), $(elapsed) s in all"
exit $status
