"""Shared helpers of the reference tests: paths, data lookup and clean skipping."""
import os
import sys
import unittest

SOURCE_DIR = os.environ.get("EP_SOURCE_DIR",
                            os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
sys.path.insert(0, os.path.join(SOURCE_DIR, "tools", "reference"))
sys.path.insert(0, os.path.join(SOURCE_DIR, "tools"))      # make_random_checkpoint, model_defs
DATA_DIR = os.path.join(SOURCE_DIR, "..", "shared", "data")


def data_path(*parts):
    """Path under the shared data folder, or None when it is absent."""
    p = os.path.join(DATA_DIR, *parts)
    return p if os.path.exists(p) else None


def main():
    """unittest.main, but exit 77 (CTest skip) when every test skipped."""
    import torch  # noqa: F401  (a missing torch is a skip, not a failure)
    result = unittest.main(exit=False).result
    ran = result.testsRun
    if not result.wasSuccessful():
        sys.exit(1)
    if ran and len(result.skipped) == ran:
        sys.exit(77)
    sys.exit(0)


def tiny_state_dict(seed=0):
    """A tiny-width random detection state_dict (tools/make_random_checkpoint.py)."""
    import make_random_checkpoint as mrc
    return mrc.make_checkpoint("detection", "tiny", seed)["state_dict"]


def tiny_checkpoint(folder, seed=0):
    """A tiny-width random detection checkpoint (official layout) saved under folder."""
    import make_random_checkpoint as mrc
    path = os.path.join(folder, f"tiny_{seed}.pth")
    mrc.write_checkpoint("detection", "tiny", seed, path)
    return path


def run_tool(name, *args):
    """Runs tools/reference/<name> with this interpreter; returns the CompletedProcess."""
    import subprocess
    script = os.path.join(SOURCE_DIR, "tools", "reference", name)
    return subprocess.run([sys.executable, script, *args], capture_output=True, text=True)
