#!/usr/bin/env python3
"""The embodied binary does not depend on OpenNI2 or libcamera (their drivers are modules loaded
when their scheme is used), and with no module to find, each such scheme is reported unavailable in one line naming the
module and where it was looked for, while the other sources are still offered.

  check_no_camera_libraries.py EMBODIED
"""
import os
import subprocess
import sys
import tempfile


def main():
    embodied = sys.argv[1]
    needed = subprocess.run(["readelf", "-d", embodied], capture_output=True, text=True, check=True).stdout
    for lib in ("libOpenNI2", "libcamera"):
        if lib in needed:
            raise SystemExit(f"FAIL: {embodied} needs {lib}:\n{needed}")
    with tempfile.TemporaryDirectory(prefix="ep_no_plugins_") as empty:
        env = dict(os.environ, EP_DRIVER_PLUGIN_DIR=empty)
        r = subprocess.run([embodied, "devices"], capture_output=True, text=True, env=env, timeout=60)
        if r.returncode != 0:
            raise SystemExit(f"FAIL: embodied devices without the modules: exit {r.returncode}\n{r.stderr}")
        for scheme in ("openni2", "libcamera"):
            lines = [l for l in r.stdout.splitlines() if f"libep_camera_{scheme}.so" in l]
            if len(lines) != 1 or "is not installed" not in lines[0] or empty not in lines[0]:
                raise SystemExit(f"FAIL: {scheme} without its module: expected one line naming the module "
                                 f"and where it was looked for:\n{r.stdout}")
        if "synthetic:" not in r.stdout:
            raise SystemExit(f"FAIL: the other sources are not offered:\n{r.stdout}")
    # With the build's modules, both schemes load (the binary's exported runtime binds them).
    r = subprocess.run([embodied, "devices"], capture_output=True, text=True, timeout=60)
    if r.returncode != 0 or "unavailable:" in r.stdout:
        raise SystemExit(f"FAIL: the build's camera modules did not load:\n{r.stdout}\n{r.stderr}")
    print("no camera library needed; missing modules refused clearly")
    return 0


if __name__ == "__main__":
    sys.exit(main())
