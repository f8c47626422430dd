"""Writes what the PyTorch reference's depth_points module makes of one depth frame, for the
bit-exactness test of ops/depth_points.

usage: depth_points_expected.py DEPTH_PNG INTRINSICS POSE AXIS_ALIGN_NPY DEPTH_SHIFT INVALID BUDGET OUT_DIR
DEPTH_PNG is a 16-bit depth image (read as epref.depth_points.read_depth does, with INVALID set
to 0; INVALID = 0 for none); INTRINSICS a 3x3 and POSE a 4x4 camera-to-world text matrix (read
as epref.frames_source.read_matrix does); AXIS_ALIGN_NPY a 4x4 float64 .npy. Writes
OUT_DIR/points.npy (every valid pixel, float32 N x 3, row-major: view_points) and
OUT_DIR/sampled.npy (stride_sample(N, BUDGET) of them). Exits 77 when cv2 or numpy is missing,
so the test can skip.
"""
import os
import sys

try:
    import cv2  # noqa: F401  (read_depth needs it)
    import numpy as np
except ImportError:
    sys.exit(77)

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tools", "reference"))
from epref.depth_points import read_depth, stride_sample, view_points  # noqa: E402
from epref.frames_source import read_matrix  # noqa: E402


def main():
    if len(sys.argv) != 9:
        print(__doc__, file=sys.stderr)
        return 2
    depth_png, intrinsics, pose, align_npy, shift, invalid, budget, out_dir = sys.argv[1:]
    invalid = int(invalid)
    depth = read_depth(depth_png, (invalid,) if invalid else ())
    k = read_matrix(intrinsics, 3, 3)
    t = read_matrix(pose, 4, 4)
    a = np.load(align_npy)
    if a.dtype != np.float64 or a.shape != (4, 4):
        print(f"{align_npy}: expected a 4x4 float64 array", file=sys.stderr)
        return 2
    points = view_points(depth, float(shift), k, a, t)
    np.save(os.path.join(out_dir, "points.npy"), np.ascontiguousarray(points))
    sampled = points[stride_sample(len(points), int(budget))]
    np.save(os.path.join(out_dir, "sampled.npy"), np.ascontiguousarray(sampled))
    return 0


if __name__ == "__main__":
    sys.exit(main())
