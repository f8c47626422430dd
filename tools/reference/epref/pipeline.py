"""A whole source through the detector, in multi-view or continuous mode."""
import os
import time
from typing import Callable, Iterator, List, Optional, Tuple

import numpy as np
import torch

from .depth_points import read_depth, sample_scene, sample_view, view_points
from .detector import Detections, Detector
from .dump import Dumper
from .fusion import projection_matrices
from .image_input import preprocess, read_bgr
from .scene import Scene, View


def load_points(path: str) -> np.ndarray:
    pts = np.load(path)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise ValueError(f"{path}: points must be N x 3, got shape {pts.shape}")
    if pts.dtype != np.float32:
        raise ValueError(f"{path}: points must be float32, got {pts.dtype}")
    return pts


def depth_points(scene: Scene, view: View) -> np.ndarray:
    """The view's deterministic 10 000-point sample from its depth image (NOTES.md 2)."""
    depth = read_depth(view.depth, scene.depth_invalid)
    return sample_view(view_points(depth, scene.depth_shift, view.depth_cam2img,
                                   scene.axis_align, view.cam2global))


def view_cloud(scene: Scene, view: View) -> np.ndarray:
    """Continuous mode: the view's given points, else its depth sample."""
    return load_points(view.points) if view.points else depth_points(scene, view)


def multiview_cloud(scene: Scene) -> np.ndarray:
    """Scene points if given; else all views' points if every view has them; else depth."""
    if scene.points:
        return load_points(scene.points)
    if all(v.points for v in scene.views):
        return np.concatenate([load_points(v.points) for v in scene.views])
    return sample_scene(np.concatenate([depth_points(scene, v) for v in scene.views]))


def view_name(view: View) -> str:
    return f"view_{view.source_index:06d}"


def frame_name(view: View) -> str:
    return f"frame_{view.source_index:06d}"


class Answer:
    def __init__(self, view: View, det: Detections, num_points: int):
        self.frame = view.source_index
        self.timestamp = view.timestamp
        self.det = det
        self.num_points = num_points


def prepare_views(scene: Scene, detector: Detector, dump: Dumper):
    """Images, scale factors, projections and image feature maps of every view."""
    images, scales, image_ms = [], [], []
    maps = None
    for v in scene.views:
        img, scale = preprocess(read_bgr(v.image))
        t0 = time.perf_counter()
        m = detector.image_features(img[None], dump=dump.sub("views") if dump else None,
                                    view_names=[view_name(v)])
        image_ms.append((time.perf_counter() - t0) * 1e3)
        maps = [[x] for x in m] if maps is None else [a + [x] for a, x in zip(maps, m)]
        scales.append(scale)
    maps = [torch.cat(level) for level in maps]
    proj = projection_matrices(scene.views, scene.axis_align)
    scale = torch.stack(scales)[:, None, :]                       # [V, 1, 2]
    if dump:
        for i, v in enumerate(scene.views):
            d = dump.sub("views").sub(view_name(v))
            d.save("projection", proj[i])
            d.save("scale_factor", scales[i])
    return maps, proj, scale, image_ms


def run_source(scene: Scene, detector: Detector, dump_root: Optional[str] = None,
               log: Callable[[str], None] = None, answer_at=None, window: Optional[int] = None) -> Iterator[Answer]:
    """Yields one Answer (multi-view) or one per view (continuous), in order.

    answer_at (continuous): the positions k in the selected views to answer at; the others
    only add their points (an answer depends on views 0..k alone, so skipping is exact).
    window (continuous): fuse only the last `window` views (k - window + 1 .. k) with the points
    of views 0..k, the batch computation the runtime's windowed incremental volume must equal;
    None fuses all views 0..k (the official behaviour).
    """
    dump = Dumper(dump_root)
    maps, proj, scale, image_ms = prepare_views(scene, detector, dump)
    if detector.cfg.mode == "multiview":
        pts = multiview_cloud(scene)
        det = detector.run(torch.from_numpy(pts), maps, proj, scale, dump)
        det.latency_ms["image"] = float(sum(image_ms))
        if log:
            log(f"multiview: {len(scene.views)} views, {len(pts)} points, {len(det.scores)} boxes, "
                f"{det.latency_ms['total'] + det.latency_ms['image']:.0f} ms")
        yield Answer(scene.views[-1], det, len(pts))
        return
    clouds: List[np.ndarray] = []
    for k, v in enumerate(scene.views):
        clouds.append(view_cloud(scene, v))
        if answer_at is not None and k not in answer_at:
            continue
        pts = np.concatenate(clouds)
        lo = 0 if window is None else max(0, k - window + 1)
        det = detector.run(torch.from_numpy(pts), [m[lo:k + 1] for m in maps], proj[lo:k + 1],
                           scale[lo:k + 1], dump.sub(frame_name(v)) if dump else None)
        det.latency_ms["image"] = image_ms[k]
        det.latency_ms["image_views_0_to_k"] = float(sum(image_ms[:k + 1]))
        if log:
            log(f"frame {v.source_index}: {len(pts)} points, {len(det.scores)} boxes, "
                f"{det.latency_ms['total']:.0f} ms")
        yield Answer(v, det, len(pts))
