"""What the parity fixture scripts (make_*_fixture.py) share: where the project and
../shared/data are, a logged subprocess, and a seeded tiny random checkpoint in the official
layout converted to a model file."""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(os.path.dirname(ROOT), "shared", "data")
SKIP = 77  # a CTest skip: the data is absent


def run(cmd):
    print("+", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)


def tool(*parts):
    return os.path.join(ROOT, "tools", *parts)


def tiny_model(kind, seed, out_dir, stem, convert_args=()):
    """Writes OUT_DIR/STEM.pth (random, official layout) and OUT_DIR/STEM.epm; returns both paths."""
    os.makedirs(out_dir, exist_ok=True)
    ckpt, model = os.path.join(out_dir, stem + ".pth"), os.path.join(out_dir, stem + ".epm")
    run([sys.executable, tool("make_random_checkpoint.py"), "--kind", kind, "--width", "tiny", "--seed", str(seed),
         "--out", ckpt])
    run([sys.executable, tool("convert_checkpoint.py"), "--kind", kind, "--checkpoint", ckpt, *convert_args,
         "--out", model])
    return ckpt, model
