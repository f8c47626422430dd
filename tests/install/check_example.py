#!/usr/bin/env python3
"""Installs the runtime and dev components of a build tree into a scratch DESTDIR, checks what
the dev component holds (the archive, the two public headers, the CMake package config, the
pkg-config file; no other header of the runtime), then builds examples/ against that installed
tree alone, once with CMake (find_package through CMAKE_PREFIX_PATH) and once with pkg-config,
and runs each build on its 3 synthetic frames: 3 answers each. The pkg-config build is C++17
with every warning an error.
"""
import argparse
import os
import shlex
import shutil
import subprocess
import sys

# The component installs' shared checks (their list of problems, a tree's files).
from check_install import check, files_under, problems


def run(cmd, env=None, timeout=300):
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
    check(r.returncode == 0, f"{' '.join(map(shlex.quote, cmd))}: exit {r.returncode}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
    return r


def check_answers(r, how):
    if r.returncode != 0:
        return
    answers = [l for l in r.stdout.splitlines() if l.startswith("answer ")]
    check(len(answers) == 3, f"{how}: {len(answers)} answers, expected 3:\n{r.stdout}")
    print(f"{how}:\n{r.stdout}", end="")


def main():
    ap = argparse.ArgumentParser()
    for opt in ("cmake", "build", "scratch", "prefix", "libdir", "includedir", "cmake-package-dir", "pkgconfig-dir",
                "examples", "model", "generator", "cxx"):
        ap.add_argument("--" + opt, required=True)
    a = ap.parse_args()
    root = os.path.join(a.scratch, "root")
    shutil.rmtree(a.scratch, ignore_errors=True)
    for component in ("runtime", "dev"):
        run([a.cmake, "--install", a.build, "--component", component], env=dict(os.environ, DESTDIR=root))
    prefix = os.path.join(root, a.prefix.lstrip("/"))
    dev_only = os.path.join(a.scratch, "dev-only")
    run([a.cmake, "--install", a.build, "--component", "dev"], env=dict(os.environ, DESTDIR=dev_only))
    if problems:
        print("\n".join(problems))
        return 1

    # What the dev component installs: its headers are the public ones only.
    dev_files = files_under(os.path.join(dev_only, a.prefix.lstrip("/")))
    headers = sorted(f for f in dev_files if f.endswith(".h") and not f.startswith("share/"))
    expected_headers = [os.path.join(a.includedir, "embodied/api/perceptron.h"),
                        os.path.join(a.includedir, "embodied/core/status.h")]
    check(headers == sorted(expected_headers), f"the dev component's headers: {headers}")
    for f in (os.path.join(a.libdir, "libembodied-perceptron.a"),
              os.path.join(a.cmake_package_dir, "EmbodiedPerceptronConfig.cmake"),
              os.path.join(a.cmake_package_dir, "EmbodiedPerceptronConfigVersion.cmake"),
              os.path.join(a.pkgconfig_dir, "embodied-perceptron.pc")):
        check(f in dev_files, f"the dev component lacks {f}")

    env = dict(os.environ)
    device = env.get("EP_VK_DEVICE", "")
    # CMake: find_package through the scratch prefix alone (no package registry, no system path
    # that could hold another install).
    cmake_build = os.path.join(a.scratch, "example-cmake")
    run([a.cmake, "-S", a.examples, "-B", cmake_build, "-G", a.generator, "-DCMAKE_BUILD_TYPE=Release",
         f"-DCMAKE_CXX_COMPILER={a.cxx}", f"-DCMAKE_PREFIX_PATH={prefix}", "-DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF",
         "-DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF"])
    if not problems:
        cache = open(os.path.join(cmake_build, "CMakeCache.txt")).read()
        found = [l for l in cache.splitlines() if l.startswith("EmbodiedPerceptron_DIR:")]
        check(found and prefix in found[0], f"find_package found {found}, not the tree under {prefix}")
        run([a.cmake, "--build", cmake_build])
    if not problems:
        check_answers(run([os.path.join(cmake_build, "detect_box_room"), a.model, device]), "CMake build")

    # pkg-config: the line examples/CMakeLists.txt shows.
    pc_env = dict(env, PKG_CONFIG_PATH=os.path.join(prefix, a.pkgconfig_dir), PKG_CONFIG_LIBDIR="")
    flags = run(["pkg-config", "--cflags", "--libs", "embodied-perceptron"], env=pc_env).stdout.split()
    check(any(f.startswith("-I" + prefix) or f.startswith("-L" + prefix) for f in flags),
          f"pkg-config's flags do not point into {prefix}: {flags}")
    binary = os.path.join(a.scratch, "detect_box_room_pkgconfig")
    if not problems:
        # The public headers are C++17 and warning-free for a consumer's strict build.
        run([a.cxx, "-std=c++17", "-O1", "-Wall", "-Wextra", "-Wpedantic", "-Werror", os.path.join(a.examples, "detect_box_room.cpp"), "-o", binary] + flags)
    if not problems:
        check_answers(run([binary, a.model, device]), "pkg-config build")

    if problems:
        print("\n".join(problems))
        return 1
    print(f"examples/ built against the installed tree under {prefix} (CMake and pkg-config), 3 answers each")
    return 0


if __name__ == "__main__":
    sys.exit(main())
