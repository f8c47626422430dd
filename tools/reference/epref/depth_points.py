"""Depth image -> points in the axis-aligned world, and the deterministic point sampling.

Both rules are documented in tools/reference/NOTES.md ("Points from depth") and reproduced
bit-exactly by the C++ runtime, so keep the operation order.
"""
import cv2
import numpy as np

from .exact_math import matmul4, transform_points

VIEW_POINT_BUDGET = 10000        # official PointSample per view
SCENE_POINT_BUDGET = 100000      # official PointSample on the multi-view concatenation


def read_depth(path: str, invalid_values=()) -> np.ndarray:
    """16-bit depth as uint16 H x W, with every value in invalid_values set to 0."""
    depth = cv2.imread(path, cv2.IMREAD_UNCHANGED)
    if depth is None:
        raise ValueError(f"{path}: cannot read the depth image")
    if depth.dtype != np.uint16 or depth.ndim != 2:
        raise ValueError(f"{path}: depth must be a single-channel 16-bit image, got "
                         f"{depth.dtype} with shape {depth.shape}")
    for bad in invalid_values:
        depth[depth == bad] = 0
    return depth


def camera_points(depth: np.ndarray, depth_shift: float, k_depth: np.ndarray):
    """Valid pixels in row-major order -> float64 camera coordinates (x, y, z arrays)."""
    v, u = np.nonzero(depth)                       # row-major: v outer, u inner
    d = depth[v, u].astype(np.float64) / float(depth_shift)
    u = u.astype(np.float64)
    v = v.astype(np.float64)
    k = np.asarray(k_depth, dtype=np.float64)
    pinhole = (k[0, 1] == 0 and k[1, 0] == 0 and k[2, 0] == 0 and k[2, 1] == 0
               and k[2, 2] == 1)
    if pinhole:
        x = ((u - k[0, 2]) * d) / k[0, 0]
        y = ((v - k[1, 2]) * d) / k[1, 1]
        return x, y, d
    # General intrinsics (skew or a non-canonical last row): inv(K) [u d, v d, d]; not part
    # of the bit-exact contract.
    kinv = np.linalg.inv(k[:3, :3])
    a, b = u * d, v * d
    x = (kinv[0, 0] * a + kinv[0, 1] * b) + kinv[0, 2] * d
    y = (kinv[1, 0] * a + kinv[1, 1] * b) + kinv[1, 2] * d
    z = (kinv[2, 0] * a + kinv[2, 1] * b) + kinv[2, 2] * d
    return x, y, z


def view_points(depth: np.ndarray, depth_shift: float, k_depth: np.ndarray,
                axis_align: np.ndarray, cam2global: np.ndarray) -> np.ndarray:
    """All valid pixels of one view in the axis-aligned world, float32 N x 3, row-major."""
    m = matmul4(axis_align, cam2global)
    x, y, z = camera_points(depth, depth_shift, k_depth)
    gx, gy, gz = transform_points(m, x, y, z)
    return np.stack([gx, gy, gz], axis=1).astype(np.float32)


def stride_sample(n: int, budget: int) -> np.ndarray:
    """Indices of the deterministic sample: all n in order if n <= budget, else i*n // budget."""
    if n <= budget:
        return np.arange(n, dtype=np.int64)
    return (np.arange(budget, dtype=np.int64) * np.int64(n)) // np.int64(budget)


def sample_view(points: np.ndarray, budget: int = VIEW_POINT_BUDGET) -> np.ndarray:
    return points[stride_sample(len(points), budget)]


def sample_scene(points: np.ndarray, budget: int = SCENE_POINT_BUDGET) -> np.ndarray:
    return points[stride_sample(len(points), budget)]
