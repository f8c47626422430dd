#!/usr/bin/env bash
# Cross-builds the arm64 Debian packages on a Debian 12 amd64 machine and checks the arm64
# binary under user-mode qemu on arm64 lavapipe (docs/packaging.md, "arm64"). Run as root;
# running it again redoes only what changed.
#
#   tools/cross_build_arm64.sh [BUILD_DIR] [SYSROOT]    (defaults: build-arm64, build-arm64-sysroot)
#
# Phases, each printing its wall time:
#   host      the cross compiler, qemu-user-static and mmdebstrap with apt-get; refused when apt
#             would remove, upgrade or downgrade any installed package
#   sysroot   an arm64 root with the target's development packages, only extracted
#             (mmdebstrap --variant=extract: nothing is installed or configured, no package of
#             this machine changes); made again only when its package list changes
#   packages  tools/build_deb.sh --arch arm64 (configure, build, cpack)
#   tests     the op parity test binary (tests/ops) in the same build
#   smoke     under qemu-aarch64-static on arm64 lavapipe, from the extracted runtime package:
#             `embodied devices`, the op parity cases of OP_TEST_FILTER, and 3 synthetic frames
#             with the demo model (3 answer lines)
#
# EP_ARM64_SOURCES: an apt sources file for the root (default: this machine's apt sources).
# EP_CMAKE_ARGS and EP_BUILD_JOBS (2) as in tools/build_deb.sh; ccache is used when installed.
set -Eeuo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=$(realpath -m "${1:-$root/build-arm64}")
sysroot=$(realpath -m "${2:-$root/build-arm64-sysroot}")
jobs=${EP_BUILD_JOBS:-2}
export EP_BUILD_JOBS=$jobs

# What runs on this machine: the cross compiler (g++-aarch64-linux-gnu, not the
# crossbuild-essential-arm64 meta package: its dpkg-cross would upgrade perl on a machine that
# is not at the latest point release), qemu, mmdebstrap, and what any package build needs.
host_packages=(g++-aarch64-linux-gnu qemu-user-static mmdebstrap
  cmake ninja-build pkg-config glslang-tools dpkg-dev file
  python3 python3-numpy python3-torch)   # the demo model (architecture-independent)
# The arm64 root: what the runtime and the op tests build against, and lavapipe.
sysroot_packages=(libvulkan-dev libopencv-core-dev libopencv-imgproc-dev libturbojpeg0-dev
  libpng-dev zlib1g-dev libv4l-dev libeigen3-dev nlohmann-json3-dev libcli11-dev
  libgtest-dev libopencv-imgcodecs-dev   # tests/ops (test_depth_points decodes with OpenCV)
  mesa-vulkan-drivers)                   # lavapipe for the smoke check
# A few fast op parity cases (20 tests, one skipped on arm64 lavapipe: no shaderFloat16), in
# their storage, texel, subgroup and tiled variants:
# dense 3D and 2D convolution (Winograd included), matmul (fp32 and fp16 weights), the sparse
# convolution's kernel map and gather-GEMM-scatter, reductions (softmax rows with subgroup
# reductions, instance norm statistics), and the half conversion against the compiler's (a
# different half type on arm64).
OP_TEST_FILTER=${OP_TEST_FILTER:-'Half.*:*Conv3dParity.MatchesReference/0:*Conv2dParity.MatchesUnfoldedReference/0:*MatmulParity.MatchesReference/odd_m_kn_bias_relu:*SparseConvParity.*/0:*SoftmaxParity.MatchesReference/large_logits_need_max:*InstanceNormParity.MatchesReference/0'}

phase_name=""
trap 'echo "cross_build_arm64: phase \"$phase_name\" failed" >&2' ERR
total_start=$(date +%s.%N)
elapsed() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }
phase() {
  phase_name=$1
  shift
  local start
  start=$(date +%s.%N)
  echo "cross_build_arm64: phase $phase_name" >&2
  "$@"
  echo "cross_build_arm64: phase $phase_name: $(elapsed "$start") s" >&2
}

installed() { dpkg-query -W -f='${Status}' "$1" 2>/dev/null | grep -q "install ok installed"; }

install_host_packages() {
  local missing=() p plan
  for p in "${host_packages[@]}"; do installed "$p" || missing+=("$p"); done
  if [ ${#missing[@]} -eq 0 ]; then
    echo "host: all ${#host_packages[@]} packages present" >&2
    return
  fi
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  plan=$(apt-get -s install --no-install-recommends "${missing[@]}")
  # "Inst name [installed version] (new version)" upgrades or downgrades; "Remv" removes.
  if grep -E '^(Remv |Inst [^ ]+ \[)' <<<"$plan" >&2; then
    echo "host: apt would remove or replace the installed packages above; install ${missing[*]} by hand" >&2
    return 1
  fi
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
}

# The root's apt sources: EP_ARM64_SOURCES, else this machine's.
root_sources() {
  if [ -n "${EP_ARM64_SOURCES:-}" ]; then
    echo "$EP_ARM64_SOURCES"
    return
  fi
  local f
  for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources; do
    [ -s "$f" ] && echo "$f"
  done
  return 0
}

make_sysroot() {
  local stamp=$sysroot/DEBIAN/packages want include sources=()
  mapfile -t sources < <(root_sources)
  # The root is made again when its packages, its sources or the way it is made change.
  want=$(printf '%s\n' "${sysroot_packages[@]}" | sort; cat "${sources[@]}"; declare -f make_sysroot)
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    echo "sysroot: $sysroot is current" >&2
    return
  fi
  # Only a root this script made is replaced; it is made beside and moved in when complete.
  if [ -e "$sysroot" ] && [ ! -f "$stamp" ]; then
    echo "sysroot: $sysroot exists and was not made here; give another" >&2
    return 1
  fi
  local new=$sysroot.partial
  rm -rf "$new"
  mkdir -p "$(dirname "$sysroot")"
  # The extract hook keeps each package's control files (DEBIAN/control/<package>) before the
  # archives go: dpkg-shlibdeps reads their symbols and shlibs files for the libraries it finds
  # in the root (packaging/CMakeLists.txt), and their postinst scripts name the alternatives.
  include=$(IFS=,; echo "${sysroot_packages[*]}")
  # shellcheck disable=SC2016 # the hook's $1 is the root, expanded by the shell mmdebstrap runs
  mmdebstrap --variant=extract --arch=arm64 --include="$include" \
    --extract-hook='mkdir -p "$1/DEBIAN/control"; for d in "$1"/var/cache/apt/archives/*.deb; do
      dpkg-deb -e "$d" "$1/DEBIAN/control/$(basename "$d" .deb)"; done' \
    bookworm "$new" "${sources[@]}" >&2
  find "$new/DEBIAN/control" -name symbols -exec cat {} + >"$new/DEBIAN/symbols"
  find "$new/DEBIAN/control" -name shlibs -exec cat {} + >"$new/DEBIAN/shlibs"
  [ -s "$new/DEBIAN/symbols" ] || { echo "sysroot: no symbols files gathered" >&2; return 1; }
  # Nothing was configured: make the links update-alternatives would (libblas.so.3 and
  # liblapack.so.3, which OpenCV needs, are alternatives).
  local link target
  while read -r link target; do
    if [ -d "$(dirname "$new$link")" ]; then ln -sfn "$target" "$new$link"; fi
  done < <(find "$new/DEBIAN/control" -name postinst -exec sed -e ':a' -e '/\\$/N; s/\\\n//; ta' {} + |
             awk '$1 == "update-alternatives" && $2 == "--install" && $3 $5 ~ /^\/[^$]*$/ { print $3, $5 }')
  # Absolute links (libz.so -> /lib/...) would point into this machine: make them relative.
  while IFS= read -r -d '' link; do
    target=$(readlink "$link")
    ln -sfn "$(realpath -m --relative-to="$(dirname "$link")" "$new$target")" "$link"
  done < <(find "$new" -type l -lname '/*' -print0)
  echo "$want" >"$new/DEBIAN/packages"
  rm -rf "$sysroot"
  mv "$new" "$sysroot"
}

build_packages() {
  local launcher=""
  if command -v ccache >/dev/null; then
    launcher="-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache"
  fi
  # Tests on in the same configuration (they install nothing): the tests phase builds test_ops.
  EP_CMAKE_ARGS="$launcher -DEP_BUILD_TESTS=ON ${EP_CMAKE_ARGS:-}" \
    "$root/tools/build_deb.sh" --arch arm64 --sysroot "$sysroot" "$build" >"$build/debs"
  cat "$build/debs" >&2
  check_depends
}

# CPack runs dpkg-shlibdeps with --ignore-missing-info: a library it could not place would
# silently be missing from Depends. Every library an arm64 file needs must be named there,
# through the shlibs or symbols file that lists its soname (or be ours).
check_depends() {
  local deb dir depends names f soname pkg bad=0
  while read -r deb; do
    case $deb in *_all.deb) continue ;; esac
    dir=$(mktemp -d)
    dpkg-deb -x "$deb" "$dir"
    depends=$(dpkg-deb -f "$deb" Depends)
    names=$(tr ',|' '\n\n' <<<"$depends" | awk '{ print $1 }')
    while IFS= read -r f; do
      for soname in $(aarch64-linux-gnu-objdump -p "$f" | awk '$1 == "NEEDED" { print $2 }'); do
        pkg=$(awk -v s="$soname" '
          { split(s, p, /\.so\.?/) }
          $1 == p[1] && $2 == p[2] { print $3; exit }
          $1 == s { print $2; exit }' "$sysroot/DEBIAN/shlibs" "$sysroot/DEBIAN/symbols")
        if [ -z "$pkg" ] || ! grep -qxF "$pkg" <<<"$names"; then
          echo "depends: $(basename "$deb"): $soname (package '${pkg:-?}') is not in Depends: $depends" >&2
          bad=1
        fi
      done
    done < <(find "$dir" -type f -exec sh -c 'head -c4 "$1" | grep -q ELF' _ {} \; -print)
    rm -rf "$dir"
    echo "depends: $(basename "$deb"): $depends" >&2
  done <"$build/debs"
  return $bad
}

build_op_tests() {
  cmake --build "$build" -j"$jobs" --target test_ops >&2
}

smoke() {
  local runtime tree qemu answers
  runtime=$(grep '/embodied-perceptron_[^_]*_arm64\.deb$' "$build/debs")
  tree=$build/smoke-root
  rm -rf "$tree"
  dpkg-deb -x "$runtime" "$tree"
  qemu=(qemu-aarch64-static -L "$sysroot")
  export VK_ICD_FILENAMES=$sysroot/usr/share/vulkan/icd.d/lvp_icd.aarch64.json EP_VK_DEVICE=llvmpipe
  # lavapipe's compiled pipelines live with the build: a clean build dir starts cold.
  export MESA_SHADER_CACHE_DIR=$build/mesa-shader-cache
  echo "smoke: embodied devices" >&2
  "${qemu[@]}" "$tree/usr/bin/embodied" devices >&2
  echo "smoke: op parity cases $OP_TEST_FILTER" >&2
  # A pattern that matches nothing would pass unnoticed.
  local tests pattern patterns name found
  tests=$("${qemu[@]}" "$build/tests/ops/test_ops" --gtest_list_tests |
          awk '/^[^ ]/ { suite = $1 } /^  / { print suite $1 }')
  IFS=: read -ra patterns <<<"$OP_TEST_FILTER"
  for pattern in "${patterns[@]}"; do
    found=0
    while read -r name; do
      # shellcheck disable=SC2053 # a gtest pattern: * and ? match as in the shell
      if [[ $name == $pattern ]]; then found=1; break; fi
    done <<<"$tests"
    [ $found -eq 1 ] || { echo "smoke: no op test matches $pattern" >&2; return 1; }
  done
  "${qemu[@]}" "$build/tests/ops/test_ops" --gtest_filter="$OP_TEST_FILTER" --gtest_brief=1 >&2
  echo "smoke: 3 synthetic frames with the packaged demo model" >&2
  answers=$("${qemu[@]}" "$tree/usr/bin/embodied" run --source synthetic: --max-frames 3 --out -)
  echo "$answers" | cut -c1-160 >&2
  [ "$(grep -c . <<<"$answers")" -eq 3 ] || { echo "smoke: expected 3 answer lines" >&2; return 1; }
}

[ "$(id -u)" -eq 0 ] || { echo "cross_build_arm64: run as root (apt-get, mmdebstrap)" >&2; exit 2; }
phase host install_host_packages
phase sysroot make_sysroot
mkdir -p "$build"
phase packages build_packages
phase tests build_op_tests
phase smoke smoke
echo "cross_build_arm64: total $(elapsed "$total_start") s" >&2
cat "$build/debs"
