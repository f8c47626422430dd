"""The in-memory scene description shared by the manifest reader and the frames: loader."""
from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np


@dataclass
class View:
    image: str                      # colour file (8-bit, any size)
    depth: str                      # 16-bit depth file
    cam2img: np.ndarray             # 4x4 float64 colour intrinsics at the colour file's size
    depth_cam2img: np.ndarray       # 4x4 float64 depth intrinsics at the depth file's size
    cam2global: np.ndarray          # 4x4 float64 camera -> raw world
    timestamp: Optional[float] = None
    points: Optional[str] = None    # N x 3 float32 .npy in the axis-aligned frame
    source_index: int = 0           # 0-based position in the source, before --every/--max-frames


@dataclass
class Scene:
    name: str
    axis_align: np.ndarray          # 4x4 float64 raw world -> axis-aligned world
    depth_shift: float              # depth units per metre
    views: List[View]
    points: Optional[str] = None    # whole-scene N x 3 float32 .npy (multi-view mode)
    # Raw depth values treated as "no measurement" besides 0 (7-Scenes writes 65535).
    depth_invalid: List[int] = field(default_factory=list)

    def select(self, every: int = 1, max_frames: Optional[int] = None) -> "Scene":
        """Every K-th view, then at most N of them (the view's source_index is kept)."""
        views = self.views[::max(1, every)]
        if max_frames is not None:
            views = views[:max_frames]
        return Scene(self.name, self.axis_align, self.depth_shift, views, self.points,
                     list(self.depth_invalid))


def pad44(m) -> np.ndarray:
    """A 3x3 or 4x4 matrix as a 4x4 float64 (a 3x3 gets an identity border)."""
    m = np.asarray(m, dtype=np.float64)
    if m.shape == (4, 4):
        return m.copy()
    if m.shape == (3, 3):
        out = np.eye(4)
        out[:3, :3] = m
        return out
    raise ValueError(f"expected a 3x3 or 4x4 matrix, got shape {m.shape}")
