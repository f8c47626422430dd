#!/usr/bin/env python3
"""A refusal is one clear line: runs a command that must be refused and checks its exit status
and that stderr is exactly one line matching the expected reason.

    check_refusal.py EXIT_STATUS REASON_REGEX COMMAND [ARGS...]
"""
import os
import re
import subprocess
import sys


def main():
    want_status, reason, cmd = int(sys.argv[1]), sys.argv[2], sys.argv[3:]
    env = dict(os.environ, LTTNG_UST_REGISTER_TIMEOUT="0")
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    lines = r.stderr.splitlines()
    problems = []
    if r.returncode != want_status:
        problems.append(f"exit status {r.returncode}, expected {want_status}")
    if len(lines) != 1:
        problems.append(f"{len(lines)} lines on stderr, expected one")
    if not any(re.search(reason, l) for l in lines):
        problems.append(f"no line matches {reason!r}")
    if problems:
        print(f"{' '.join(cmd)}:\n  " + "\n  ".join(problems) + f"\nstderr:\n{r.stderr}stdout:\n{r.stdout}")
        return 1
    print(f"refused (exit {r.returncode}): {lines[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
