#!/usr/bin/env python3
"""CTest fixture: a seeded tiny random detection checkpoint in the official layout, converted to
a model file, for the CLI and pipeline tests (no data needed).

    make_tiny_model.py OUT_DIR
"""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main():
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    ckpt = os.path.join(out, "tiny-detection.pth")
    model = os.path.join(out, "tiny-detection.epm")
    py = sys.executable
    subprocess.run([py, os.path.join(ROOT, "tools", "make_random_checkpoint.py"), "--kind", "detection", "--width", "tiny",
                    "--seed", "3", "--out", ckpt], check=True, stdout=subprocess.DEVNULL)
    subprocess.run([py, os.path.join(ROOT, "tools", "convert_checkpoint.py"), "--kind", "detection", "--checkpoint", ckpt,
                    "--out", model], check=True, stdout=subprocess.DEVNULL)
    return 0


if __name__ == "__main__":
    sys.exit(main())
