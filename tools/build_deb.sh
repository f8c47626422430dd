#!/usr/bin/env bash
# Builds the Debian packages (docs/packaging.md): a Release build installed under /usr with the
# demo model, then CPack's DEB generator. Prints the paths of the .deb files.
#
#   tools/build_deb.sh [BUILD_DIR]     (default: build-deb)
#
# EP_CMAKE_ARGS adds configure arguments (a compiler launcher, say); EP_BUILD_JOBS the build's
# parallelism (2).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build-deb}
jobs=${EP_BUILD_JOBS:-2}
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_INSTALL_PREFIX=/usr \
  -DEP_DEMO_MODEL=ON -DEP_BUILD_TREE_PATHS=OFF -DEP_BUILD_TESTS=OFF -DEP_BUILD_BENCH=OFF ${EP_CMAKE_ARGS:-} >&2
# The binary (its camera driver modules are built with it), the embeddable library and the demo model.
cmake --build "$build" -j"$jobs" --target embodied embodied_perceptron demo_model >&2
(cd "$build" && cpack -G DEB >&2)
ls "$build"/*.deb
