#!/usr/bin/env python3
"""Installs each component of a build tree into a scratch DESTDIR and checks what lands there:
the binary, the model definitions, the unit, the config (runtime); each camera driver module in
the directory the loader searches, and only in its own component; the scripts and their
wrappers (tools). Then runs the installed binary on its installed config without --model (the
demo model beside it) and checks the answers, and one tools wrapper.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

problems = []


def check(ok, what):
    if not ok:
        problems.append(what)
    return ok


def install(a, component):
    dest = os.path.join(a.scratch, component)
    shutil.rmtree(dest, ignore_errors=True)
    env = dict(os.environ, DESTDIR=dest)
    r = subprocess.run([a.cmake, "--install", a.build, "--component", component], env=env, capture_output=True, text=True)
    check(r.returncode == 0, f"cmake --install --component {component}: exit {r.returncode}\n{r.stderr}")
    return dest


def files_under(root):
    out = set()
    for d, _, names in os.walk(root):
        for n in names:
            out.add(os.path.relpath(os.path.join(d, n), root))
    return out


def under(dest, path):
    """DEST + PATH, PATH being absolute or relative to the prefix."""
    return os.path.join(dest, (path if os.path.isabs(path) else os.path.join(a.prefix, path)).lstrip("/"))


def check_runtime(dest):
    binary = under(dest, os.path.join(a.bindir, "embodied"))
    check(os.access(binary, os.X_OK), f"no executable {binary}")
    models = under(dest, os.path.join(a.datadir, "embodied-perceptron", "models"))
    for kind in ("detection", "grounding", "occupancy"):
        check(os.path.isfile(os.path.join(models, kind + ".json")), f"no model definition {kind}.json in {models}")
    unit = under(dest, os.path.join(a.unit_dir, "embodied-perceptron.service"))
    config = under(dest, os.path.join(a.config_dir, "embodied.conf"))
    if check(os.path.isfile(unit), f"no unit {unit}"):
        text = open(unit).read()
        exec_start = f"ExecStart={os.path.join(a.prefix, a.bindir, 'embodied')} run --config {a.config_dir}/embodied.conf"
        for line in (exec_start, "Restart=on-failure", "KillSignal=SIGTERM", "StandardError=journal"):
            check(line in text.splitlines(), f"the unit lacks the line '{line}'")
    check(os.path.isfile(config), f"no config {config}")
    plugins = under(dest, a.plugin_dir)
    check(not os.path.exists(plugins) or not os.listdir(plugins), "component runtime installs camera driver modules")
    return binary, models, config


def run_installed(binary, models, config):
    demo = os.path.join(models, "demo-detection.epm")
    if not os.path.exists(demo):
        shutil.copyfile(a.demo_model, demo)
    cmd = [binary, "run", "--config", config, "--source", "synthetic:?frames=2&width=160&height=120", "--max-frames", "2",
           "--out", "-", "--quiet"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    if not check(r.returncode == 0, f"{' '.join(cmd)}: exit {r.returncode}\n{r.stderr}"):
        return
    lines = r.stdout.splitlines()
    check(len(lines) == 2, f"{len(lines)} answers from the installed binary, expected 2")
    for l in lines:
        check("boxes" in json.loads(l), f"an answer without boxes: {l[:200]}")
    os.remove(demo)  # without the demo model, the model is required again
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    check(r.returncode == 2 and "--model is required" in r.stderr,
          f"without the demo model: exit {r.returncode}, stderr {r.stderr!r}")


def check_driver(driver):
    dest = install(a, driver)
    module = under(dest, os.path.join(a.plugin_dir, f"libep_camera_{driver}.so"))
    check(os.path.isfile(module), f"no module {module}")
    check(files_under(dest) == {os.path.relpath(module, dest)},
          f"component {driver} installs more than its module: {sorted(files_under(dest))}")


def check_tools(dest):
    tools = under(dest, os.path.join(a.datadir, "embodied-perceptron", "tools"))
    for f in ("convert_checkpoint.py", "make_random_checkpoint.py", "model_defs.py", "model_file.py",
              "reference/detect.py", "reference/epref/detector.py", "text/bpe_tokenizer.py"):
        check(os.path.isfile(os.path.join(tools, f)), f"no {f} in {tools}")
    wrapper = under(dest, os.path.join(a.bindir, "embodied-make-random-checkpoint"))
    if check(os.access(wrapper, os.X_OK), f"no executable {wrapper}"):
        r = subprocess.run([wrapper, "--help"], capture_output=True, text=True, timeout=120)
        check(r.returncode == 0 and "--kind" in r.stdout, f"{wrapper} --help: exit {r.returncode}\n{r.stderr}")


def main():
    global a
    ap = argparse.ArgumentParser()
    for opt in ("cmake", "build", "scratch", "prefix", "bindir", "datadir", "plugin-dir", "unit-dir", "config-dir",
                "drivers", "demo-model"):
        ap.add_argument("--" + opt, required=True)
    a = ap.parse_args()
    runtime = install(a, "runtime")
    binary, models, config = check_runtime(runtime)
    if not problems:
        run_installed(binary, models, config)
    for d in filter(None, a.drivers.split(",")):
        check_driver(d)
    tools = install(a, "tools")
    # The tools read the definitions of the runtime component, as the packages install them.
    shutil.copytree(runtime, tools, dirs_exist_ok=True)
    check_tools(tools)
    if problems:
        print("\n".join(problems))
        return 1
    print(f"installed tree checked: runtime, tools, drivers [{a.drivers}]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
