"""The 7-Scenes / 3DMatch `frames:` layout and its z-up axis alignment.

Layout: frame-XXXXXX.color.jpg|png, frame-XXXXXX.depth.png, frame-XXXXXX.pose.txt (4x4
camera-to-world), camera-intrinsics.txt (3x3, spaces or tabs), either flat in DIR or in seq-*/
sub-folders; optional gravity-direction.txt (a 3-vector pointing down in the world frame).
The discovery and alignment rules are specified in tools/reference/NOTES.md and shared with
the C++ driver; do not change them without changing both.
"""
import os
import re

import numpy as np

from .depth_points import camera_points, read_depth
from .exact_math import matmul4, transform_points
from .scene import Scene, View, pad44

DEPTH_SHIFT = 1000.0            # millimetre PNGs in both 7-Scenes and 3DMatch/SUN3D
INVALID_DEPTH = (65535,)        # 7-Scenes marks missing depth with 65535
FLOOR_FRAMES = 5                # frames used to estimate the floor height
FLOOR_PERCENTILE = 0.01         # the floor is the 1st percentile of z (lower order statistic)

_COLOR = re.compile(r"^frame-(\d+)\.color\.(jpg|png)$")


class FramesError(ValueError):
    pass


def read_matrix(path: str, rows: int, cols: int) -> np.ndarray:
    """Whitespace-separated numbers (spaces or tabs, any line breaks) as a float64 matrix."""
    with open(path, "r", encoding="utf-8") as f:
        tokens = f.read().split()
    if len(tokens) != rows * cols:
        raise FramesError(f"{path}: expected {rows * cols} numbers, found {len(tokens)}")
    try:
        values = [float(t) for t in tokens]
    except ValueError as e:
        raise FramesError(f"{path}: {e}") from e
    return np.array(values, dtype=np.float64).reshape(rows, cols)


def _frames_in(folder: str):
    """(index, colour path) of the frames directly in folder, by frame number; jpg before png."""
    found = {}
    for name in os.listdir(folder):
        m = _COLOR.match(name)
        if not m:
            continue
        idx = int(m.group(1))
        if idx not in found or m.group(2) == "jpg":
            found[idx] = (m.group(1), os.path.join(folder, name))
    return [found[i] for i in sorted(found)]


def discover_frames(root: str):
    """Ordered list of (colour, depth, pose) paths: flat frames, else seq-*/ folders by name."""
    if not os.path.isdir(root):
        raise FramesError(f"{root}: not a directory")
    folders = [root] if _frames_in(root) else sorted(
        os.path.join(root, d) for d in os.listdir(root)
        if d.startswith("seq-") and os.path.isdir(os.path.join(root, d)))
    frames = []
    for folder in folders:
        for digits, color in _frames_in(folder):
            depth = os.path.join(folder, f"frame-{digits}.depth.png")
            pose = os.path.join(folder, f"frame-{digits}.pose.txt")
            for p in (depth, pose):
                if not os.path.isfile(p):
                    raise FramesError(f"{color}: missing {os.path.basename(p)}")
            frames.append((color, depth, pose))
    if not frames:
        raise FramesError(f"{root}: no frame-XXXXXX.color.jpg|png flat or in seq-*/")
    return frames


def up_rotation(gravity) -> np.ndarray:
    """3x3 float64: the smallest rotation taking up = -gravity/|gravity| to +z (Rodrigues)."""
    g = np.asarray(gravity, dtype=np.float64)
    norm = float(np.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]))
    if not np.isfinite(norm) or norm == 0.0:
        raise FramesError("gravity direction must be a finite non-zero 3-vector")
    u = -g / norm
    # v = u x e_z, c = u . e_z
    v = np.array([u[1], -u[0], 0.0])
    c = u[2]
    s2 = v[0] * v[0] + v[1] * v[1]
    if s2 < 1e-24:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    vx2 = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            vx2[i, j] = (vx[i, 0] * vx[0, j] + vx[i, 1] * vx[1, j]) + vx[i, 2] * vx[2, j]
    return np.eye(3) + vx + vx2 * ((1.0 - c) / s2)


def floor_height(rot4: np.ndarray, frames, k_depth: np.ndarray) -> float:
    """1st-percentile ('lower') z, after rotation, of all valid points of the first frames."""
    zs = []
    for color, depth_path, pose_path in frames[:FLOOR_FRAMES]:
        depth = read_depth(depth_path, INVALID_DEPTH)
        m = matmul4(rot4, read_matrix(pose_path, 4, 4))
        x, y, z = camera_points(depth, DEPTH_SHIFT, k_depth)
        zs.append(transform_points(m, x, y, z)[2])
    z = np.sort(np.concatenate(zs)) if zs else np.zeros(0)
    if len(z) == 0:
        return 0.0
    return float(z[int(np.floor(FLOOR_PERCENTILE * (len(z) - 1)))])


def axis_alignment(frames, k_depth: np.ndarray, gravity) -> np.ndarray:
    """4x4 float64 raw world -> z-up world, floor at z = 0, first camera at x = y = 0."""
    rot4 = np.eye(4)
    rot4[:3, :3] = up_rotation(gravity)
    first = matmul4(rot4, read_matrix(frames[0][2], 4, 4))
    align = rot4.copy()
    align[0, 3] = -first[0, 3]
    align[1, 3] = -first[1, 3]
    align[2, 3] = -floor_height(rot4, frames, k_depth)
    return align


def read_frames_dir(root: str) -> Scene:
    frames = discover_frames(root)
    intr_path = os.path.join(root, "camera-intrinsics.txt")
    if not os.path.isfile(intr_path):
        raise FramesError(f"{root}: missing camera-intrinsics.txt")
    k = pad44(read_matrix(intr_path, 3, 3))
    grav_path = os.path.join(root, "gravity-direction.txt")
    if os.path.isfile(grav_path):
        align = axis_alignment(frames, k, read_matrix(grav_path, 3, 1)[:, 0])
    else:
        align = np.eye(4)
    views = [View(image=c, depth=d, cam2img=k.copy(), depth_cam2img=k.copy(),
                  cam2global=read_matrix(p, 4, 4), timestamp=None, source_index=i)
             for i, (c, d, p) in enumerate(frames)]
    return Scene(name=os.path.basename(os.path.normpath(root)), axis_align=align,
                 depth_shift=DEPTH_SHIFT, views=views, depth_invalid=list(INVALID_DEPTH))
