#!/usr/bin/env python3
"""SIGINT / SIGTERM stop `embodied run` cleanly with every output flushed.

    check_shutdown.py EMBODIED MODEL

Continuous: the loop is signalled once two answers are out; it must exit 0 within the timeout,
print its summary, and leave only complete JSON lines, one overlay PNG, one top-down PNG and one PLY per answer.
Multi-view: signalled once three views are taken (each says so on stderr), it must still write
its one answer, on the views taken. Every wait is for what the run reports, not a fixed time.
"""
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

SOURCE = "synthetic:?frames=100000&width=160&height=120"
VIEWS = 3  # multi-view: views taken before the signal


def wait_for_lines(path, n, proc, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc.poll() is not None:
            return False
        if os.path.exists(path) and open(path, "rb").read().count(b"\n") >= n:
            return True
        time.sleep(0.1)
    return False


def check_ply(path):
    data = open(path, "rb").read()
    head, sep, body = data.partition(b"end_header\n")
    if not sep or not head.startswith(b"ply\n"):
        return f"{path}: no complete PLY header"
    counts = [int(l.split()[2]) for l in head.decode().splitlines() if l.startswith("element ")]
    if not counts:
        return f"{path}: no elements"
    return None


def run_continuous(embodied, model, sig, tmp, env):
    out = os.path.join(tmp, f"answers_{sig.name}.jsonl")
    overlay, ply = os.path.join(tmp, f"overlay_{sig.name}"), os.path.join(tmp, f"ply_{sig.name}")
    top = os.path.join(tmp, f"map_{sig.name}")
    proc = subprocess.Popen([embodied, "run", "--model", model, "--source", SOURCE, "--out", out, "--overlay", overlay,
                             "--ply", ply, "--top-down", top], env=env, stderr=subprocess.PIPE, text=True)
    try:
        if not wait_for_lines(out, 2, proc, 300):
            return f"{sig.name}: no two answers before the timeout (exit {proc.poll()})"
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return f"{sig.name}: did not stop within 120 s of the signal"
    if proc.returncode != 0:
        return f"{sig.name}: exit {proc.returncode}\n{err}"
    if " answers, " not in err:
        return f"{sig.name}: no summary line on stderr:\n{err}"
    text = open(out).read()
    if not text.endswith("\n"):
        return f"{sig.name}: the last answer line is cut"
    lines = [json.loads(l) for l in text.splitlines()]
    frames = [a["frame"] for a in lines]
    if frames != list(range(len(lines))):
        return f"{sig.name}: answers of frames {frames}"
    if f"{len(lines)} answers" not in err:
        return f"{sig.name}: summary does not count the {len(lines)} answers written:\n{err}"
    pngs, plys = sorted(os.listdir(overlay)), sorted(os.listdir(ply))
    want_png = [f"frame_{f:06d}.png" for f in frames]
    want_ply = [f"frame_{f:06d}.ply" for f in frames]
    maps = sorted(os.listdir(top))
    if pngs != want_png or plys != want_ply or maps != want_png:
        return f"{sig.name}: outputs {pngs} / {maps} / {plys} for answers of frames {frames}"
    for d in (overlay, top):
        for p in pngs:
            data = open(os.path.join(d, p), "rb").read()
            if not data.startswith(b"\x89PNG\r\n\x1a\n") or not data.endswith(b"IEND\xaeB`\x82"):
                return f"{sig.name}: {d}/{p} is not a complete PNG"
    for p in plys:
        bad = check_ply(os.path.join(ply, p))
        if bad:
            return bad
    print(f"{sig.name}: stopped after {len(lines)} answers, all lines, overlays, maps and PLY files complete")
    return None


def run_multiview(embodied, model, tmp, env):
    out = os.path.join(tmp, "multiview.jsonl")
    proc = subprocess.Popen([embodied, "run", "--model", model, "--source", SOURCE, "--out", out, "--mode", "multiview",
                             "--window", "4"], env=env, stderr=subprocess.PIPE, text=True)
    # The start line comes after the signal handlers are installed; each view taken says so.
    # Signal once three views are in.
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True)
    reader.start()
    end = time.monotonic() + 300
    while sum(": view taken;" in l for l in list(lines)) < VIEWS and proc.poll() is None and time.monotonic() < end:
        time.sleep(0.1)
    if proc.poll() is not None:
        return f"multiview: ended before the signal (exit {proc.returncode})\n{''.join(lines)}"
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=180)
        reader.join(timeout=10)
        err = "".join(lines)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return "multiview: did not stop within 180 s of the signal"
    if proc.returncode != 0:
        return f"multiview: exit {proc.returncode}\n{err}"
    answers = [json.loads(l) for l in open(out).read().splitlines()]
    if len(answers) != 1 or "boxes" not in answers[0]:
        return f"multiview: {len(answers)} answers after SIGINT, one expected\n{err}"
    taken = sum(": view taken;" in l for l in err.splitlines())
    if taken < VIEWS or answers[0]["frame"] != taken - 1:
        return f"multiview: the answer (frame {answers[0]['frame']}) is not on the {taken} views taken\n{err}"
    print(f"multiview: SIGINT after some views, one answer of frame {answers[0]['frame']}")
    return None


def main():
    embodied, model = sys.argv[1], sys.argv[2]
    env = dict(os.environ, LTTNG_UST_REGISTER_TIMEOUT="0")
    with tempfile.TemporaryDirectory() as tmp:
        for problem in (run_continuous(embodied, model, signal.SIGINT, tmp, env),
                        run_continuous(embodied, model, signal.SIGTERM, tmp, env), run_multiview(embodied, model, tmp, env)):
            if problem:
                print(problem)
                return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
