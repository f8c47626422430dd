#!/usr/bin/env python3
"""embodied run --out unix:PATH and tcp:HOST:PORT with two clients, one reading and one stalled:
the reader receives every answer line, in order, equal to what a file run writes; the stalled
client is cut off with a count (stderr); the run ends with exit 0 and every frame answered.

  check_stream.py EMBODIED MODEL
"""
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import threading

FRAMES = 24
SOURCE = f"synthetic:?frames={FRAMES}&width=160&height=120"
BOXES = ["--max-boxes", "40"]  # lines of a few kB, whatever the random model finds


def start(embodied, model, out):
    cmd = [embodied, "run", "--model", model, "--source", SOURCE, "--out", out] + BOXES
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def stream_address(proc, lines):
    """Reads stderr up to the line that names the stream (the socket listens from then on)."""
    for line in proc.stderr:
        lines.append(line)
        m = re.search(r"answers stream on (\S+)", line)
        if m:
            return m.group(1)
    raise SystemExit("FAIL: the run never said where it streams:\n" + "".join(lines))


def connect(address, rcvbuf=None):
    if address.startswith("unix:"):
        s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        target = address[5:]
    else:
        host, port = address[4:].rsplit(":", 1)
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        target = (host, int(port))
    if rcvbuf:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    s.connect(target)
    return s


def read_all(sock, out):
    buf = b""
    while True:
        chunk = sock.recv(65536)
        if not chunk:
            break
        buf += chunk
    out.extend(buf.decode().splitlines())


def frames_of(lines):
    return [json.loads(l)["frame"] for l in lines]


def run_case(embodied, model, out, tmp):
    proc = start(embodied, model, out)
    err = []
    address = stream_address(proc, err)
    stalled = connect(address, rcvbuf=2048)  # never read until the run has ended
    reader = connect(address)
    got = []
    t = threading.Thread(target=read_all, args=(reader, got))
    t.start()
    rest = proc.stderr.read()
    err.append(rest)
    code = proc.wait(timeout=600)
    t.join(timeout=60)
    stalled.close()
    reader.close()
    stderr = "".join(err)
    if code != 0:
        raise SystemExit(f"FAIL {out}: exit {code}\n{stderr}")
    if frames_of(got) != list(range(FRAMES)):
        raise SystemExit(f"FAIL {out}: the reader got frames {frames_of(got)}\n{stderr}")
    if "cut off" not in stderr:
        raise SystemExit(f"FAIL {out}: the stalled client was not cut off:\n{stderr}")
    m = re.search(r"(\d+) client\(s\) cut off, (\d+) line\(s\) lost", stderr)
    if not m or int(m.group(1)) != 1 or int(m.group(2)) == 0:
        raise SystemExit(f"FAIL {out}: expected one client cut off with lines lost:\n{stderr}")
    return got


def main():
    embodied, model = sys.argv[1], sys.argv[2]
    with tempfile.TemporaryDirectory(prefix="ep_stream_") as tmp:
        ref = os.path.join(tmp, "answers.jsonl")
        subprocess.run([embodied, "run", "--model", model, "--source", SOURCE, "--out", ref, "--quiet"] + BOXES, check=True)
        want = [json.loads(l) for l in open(ref)]
        # A ring and kernel buffers smaller than what the answers add up to force the stalled
        # client's cut-off (each line is a few kB; 24 of them).
        opts = "ring=32768&max_dropped=2&sndbuf=4096"
        for out in [f"unix:{tmp}/answers.sock?{opts}", f"tcp:127.0.0.1:0?{opts}"]:
            got = [json.loads(l) for l in run_case(embodied, model, out, tmp)]
            for a, b in zip(got, want):
                # What differs between two runs of the same frames: timings and memory.
                a, b = dict(a), dict(b)
                for k in ("latency_ms", "memory"):
                    a.pop(k, None), b.pop(k, None)
                if a != b:
                    raise SystemExit(f"FAIL {out}: frame {a['frame']} differs from the file run's")
        if os.path.exists(f"{tmp}/answers.sock"):
            raise SystemExit("FAIL: the socket file was left behind")
    print("stream: reader got every line in order, stalled client cut off (unix and tcp)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
