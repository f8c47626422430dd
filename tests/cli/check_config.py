#!/usr/bin/env python3
"""`embodied run --config FILE` (docs/config-file.md): a file gives the same answers as the
equivalent flags, the command line wins over the file, and bad files are refused in one line.

    check_config.py EMBODIED MODEL
"""
import json
import os
import subprocess
import sys
import tempfile

SOURCE = "synthetic:?frames=6&width=160&height=120"
# Settings that each change the answers from the defaults: 3 frames of 6, every second one, at
# most 2 boxes per answer, a 2-view window, the decoded pitch and roll.
FLAGS = ["--source", SOURCE, "--max-frames", "3", "--every", "2", "--max-boxes", "2", "--window", "2",
         "--keep-pitch-roll", "--quiet"]
CONFIG = f"""# the same settings as FLAGS
source = "{SOURCE}"
max-frames = 3
every = 2
max-boxes = 2
window = 2
keep-pitch-roll = true
quiet = true
"""


def run(embodied, args, env):
    return subprocess.run([embodied, "run"] + args, env=env, capture_output=True, text=True, timeout=300)


def answers(path):
    # What the answers say, without the timings and memory figures that differ from run to run.
    return [{k: a[k] for k in ("frame", "boxes", "counters")} for a in map(json.loads, open(path))]


def refused(r, want):
    lines = r.stderr.splitlines()
    if r.returncode != 2 or len(lines) != 1 or want not in lines[0]:
        return f"expected exit 2 and one line with {want!r}, got exit {r.returncode}:\n{r.stderr}"
    return None


def main():
    embodied, model = sys.argv[1], sys.argv[2]
    env = dict(os.environ, LTTNG_UST_REGISTER_TIMEOUT="0")
    problems = []
    with tempfile.TemporaryDirectory() as tmp:
        def path(name):
            return os.path.join(tmp, name)

        def config(name, text):
            with open(path(name), "w") as f:
                f.write(text)
            return path(name)

        cfg = config("run.toml", f'model = "{model}"\n' + CONFIG)
        by_flags = run(embodied, ["--model", model, "--out", path("flags.jsonl")] + FLAGS, env)
        by_file = run(embodied, ["--config", cfg, "--out", path("file.jsonl")], env)
        for name, r in (("flags", by_flags), ("file", by_file)):
            if r.returncode != 0:
                print(f"the run by {name} failed (exit {r.returncode}):\n{r.stderr}")
                return 1
        want, got = answers(path("flags.jsonl")), answers(path("file.jsonl"))
        if got != want:
            problems.append(f"the file's answers differ from the flags':\n{got}\n{want}")
        if [a["frame"] for a in got] != [0, 2, 4] or any(len(a["boxes"]) > 2 for a in got):
            problems.append(f"the file's settings did not take: frames {[a['frame'] for a in got]}, "
                            f"boxes {[len(a['boxes']) for a in got]}")

        # The command line wins over the file.
        r = run(embodied, ["--config", cfg, "--max-frames", "1", "--out", path("override.jsonl")], env)
        if r.returncode != 0 or [a["frame"] for a in answers(path("override.jsonl"))] != [0]:
            problems.append(f"--max-frames 1 over the file's 3: exit {r.returncode}\n{r.stderr}")

        # Refusals: one line, exit 2, naming what is wrong.
        for name, text, args, want in (
                ("unknown.toml", f'model = "{model}"\nmax_frame = 3\n', [], "unknown key 'max_frame'"),
                ("section.toml", f'model = "{model}"\n[run]\nevery = 2\n', [], "[run]"),
                ("zero.toml", f'model = "{model}"\nevery = 0\n', [], "--every: '0' is not a positive count"),
                ("both.toml", f'model = "{model}"\nup = "-y"\naxis-align = "identity"\n', [],
                 "both say how the scene is aligned"),
                ("nomodel.toml", "every = 2\n", [], "--model is required")):
            bad = refused(run(embodied, ["--config", config(name, text)] + args, env), want)
            if bad:
                problems.append(f"{name}: {bad}")
        bad = refused(run(embodied, ["--config", path("absent.toml")], env), "absent.toml")
        if bad:
            problems.append(f"a missing file: {bad}")
    for p in problems:
        print("FAIL:", p)
    if not problems:
        print("the file answers as the flags do, the command line wins, bad files are refused")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
