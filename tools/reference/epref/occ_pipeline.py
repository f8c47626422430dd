"""A whole source through the occupancy network, in multi-view or continuous mode."""
import base64
import time
from typing import Callable, Iterator, List, Optional

import numpy as np
import torch

from .depth_points import stride_sample
from .dump import Dumper
from .fusion import projection_matrices
from .image_input import preprocess, read_bgr
from .occupancy import (GRID_ORIGIN, N_VOXELS, POINT_CLOUD_RANGE, PRIOR_RANGE, SCENE_POINT_BUDGET,
                        Occupancy, OccupancyNet, range_filter)
from .pipeline import frame_name, load_points, view_cloud, view_name
from .scene import Scene, View


class OccAnswer:
    def __init__(self, view: View, occ: Occupancy):
        self.frame = view.source_index
        self.timestamp = view.timestamp
        self.occ = occ


def prepare_views(scene: Scene, net: OccupancyNet, dump: Dumper):
    """FPN P2 maps, projections and scale factors of every view."""
    maps, scales, image_ms = [], [], []
    for v in scene.views:
        img, scale = preprocess(read_bgr(v.image))
        t0 = time.perf_counter()
        maps.append(net.image_features(img[None], dump=dump.sub("views") if dump else None,
                                       view_names=[view_name(v)]))
        image_ms.append((time.perf_counter() - t0) * 1e3)
        scales.append(scale)
    proj = projection_matrices(scene.views, scene.axis_align)
    if dump:
        for i, v in enumerate(scene.views):
            d = dump.sub("views").sub(view_name(v))
            d.save("projection", proj[i])
            d.save("scale_factor", scales[i])
    return torch.cat(maps), proj, torch.stack(scales)[:, None, :], image_ms


def multiview_points(scene: Scene) -> np.ndarray:
    """mv-occ: the scene's points (given, else every view's cloud concatenated), range-filtered,
    then the deterministic 100 000-point sample."""
    if scene.points:
        pts = load_points(scene.points)
    else:
        pts = np.concatenate([view_cloud(scene, v) for v in scene.views])
    pts = range_filter(pts)
    return pts[stride_sample(len(pts), SCENE_POINT_BUDGET)]


def run_occupancy_source(scene: Scene, net: OccupancyNet, mode: str, dump_root: Optional[str] = None,
                         log: Callable[[str], None] = None, answer_at=None,
                         window: Optional[int] = None) -> Iterator[OccAnswer]:
    """One answer (multiview) or one per view (continuous), in order.

    Continuous step k (the intended cont-occ semantics, NOTES.md 9.4): the image volume of views
    k - window + 1 .. k (all views 0..k without a window) and the range-filtered points of views
    0..k, no resampling. answer_at: the positions k to answer at (the others only add points).
    """
    dump = Dumper(dump_root)
    maps, proj, scale, image_ms = prepare_views(scene, net, dump)
    if mode == "multiview":
        pts = multiview_points(scene)
        occ = net.run(pts, maps, proj, scale, dump)
        occ.latency_ms["image"] = float(sum(image_ms))
        if log:
            log(f"multiview: {len(scene.views)} views, {len(pts)} points, "
                f"{int((occ.labels > 0).sum())} occupied cells, {occ.latency_ms['total']:.0f} ms")
        yield OccAnswer(scene.views[-1], occ)
        return
    clouds: List[np.ndarray] = []
    for k, v in enumerate(scene.views):
        clouds.append(view_cloud(scene, v))
        if answer_at is not None and k not in answer_at:
            continue
        pts = range_filter(np.concatenate(clouds))
        lo = 0 if window is None else max(0, k - window + 1)
        occ = net.run(pts, maps[lo:k + 1], proj[lo:k + 1], scale[lo:k + 1],
                      dump.sub(frame_name(v)) if dump else None)
        occ.latency_ms["image"] = image_ms[k]
        if log:
            log(f"frame {v.source_index}: {len(pts)} points, {int((occ.labels > 0).sum())} occupied cells, "
                f"{occ.latency_ms['total']:.0f} ms")
        yield OccAnswer(v, occ)


def occupancy_record(answer: OccAnswer, class_names: List[str]) -> dict:
    """The JSON line of `embodied run --task occupancy`: frame, timestamp, occupancy, latency."""
    labels = np.ascontiguousarray(answer.occ.labels, dtype=np.uint8)   # [x][y][z], z fastest
    return {"frame": answer.frame, "timestamp": answer.timestamp,
            "occupancy": {"shape": list(N_VOXELS),
                          "origin": [POINT_CLOUD_RANGE[0], POINT_CLOUD_RANGE[1],
                                     round(PRIOR_RANGE[2] + GRID_ORIGIN[2], 6)],
                          "cell_size": round((PRIOR_RANGE[3] - PRIOR_RANGE[0]) / N_VOXELS[0], 6),
                          "labels_b64": base64.b64encode(labels.tobytes()).decode("ascii"),
                          "class_names": list(class_names)},
            "latency_ms": {k: round(float(v), 3) for k, v in answer.occ.latency_ms.items()},
            "num_points": answer.occ.num_points}
