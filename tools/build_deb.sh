#!/usr/bin/env bash
# Builds the Debian packages (docs/packaging.md): a Release build installed under /usr with the
# demo model, then CPack's DEB generator. Prints the paths of the .deb files.
#
#   tools/build_deb.sh [--arch ARCH --sysroot DIR] [BUILD_DIR]     (default: build-deb)
#
# --arch cross-builds for another Debian architecture (arm64) with the toolchain file
# cmake/toolchains/<its GNU type>.cmake against DIR, a root holding the target's libraries
# (tools/cross_build_arm64.sh makes it and runs this script).
# EP_CMAKE_ARGS adds configure arguments (a compiler launcher, say); EP_BUILD_JOBS the build's
# parallelism (2).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
arch=""
sysroot=""
while [ $# -gt 0 ]; do
  case $1 in
    --arch) arch=${2:?--arch needs an architecture}; shift 2 ;;
    --sysroot) sysroot=${2:?--sysroot needs a directory}; shift 2 ;;
    -*) echo "usage: $0 [--arch ARCH --sysroot DIR] [BUILD_DIR]" >&2; exit 2 ;;
    *) break ;;
  esac
done
build=${1:-$root/build-deb}
jobs=${EP_BUILD_JOBS:-2}
cross=()
if [ -n "$arch" ] && [ "$arch" != "$(dpkg --print-architecture)" ]; then
  toolchain=$root/cmake/toolchains/$(dpkg-architecture -a"$arch" -qDEB_HOST_GNU_TYPE 2>/dev/null).cmake
  [ -f "$toolchain" ] || { echo "build_deb: no toolchain file for $arch ($toolchain)" >&2; exit 2; }
  [ -d "$sysroot" ] || { echo "build_deb: --arch $arch needs --sysroot DIR, the target's root" >&2; exit 2; }
  cross=(-DCMAKE_TOOLCHAIN_FILE="$toolchain" -DEP_SYSROOT="$(cd "$sysroot" && pwd)")
fi
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=/usr \
  -DEP_DEMO_MODEL=ON -DEP_BUILD_TREE_PATHS=OFF -DEP_BUILD_TESTS=OFF -DEP_BUILD_BENCH=OFF \
  "${cross[@]}" ${EP_CMAKE_ARGS:-} >&2
# The binary (its camera driver modules are built with it), the embeddable library and the demo model.
cmake --build "$build" -j"$jobs" --target embodied embodied_perceptron demo_model >&2
(cd "$build" && cpack -G DEB >&2)
ls "$build"/*.deb
