"""The detection network for one answer: points + views -> boxes, with every tensor dumped."""
import time
from dataclasses import dataclass, field
from typing import Dict, List

import numpy as np
import torch

from .bev_nms import multiclass_nms
from .box_decode import decode_boxes
from .checkpoint import Params, detection_dims
from .dump import Dumper
from .fusion import sample_views
from .head import head_forward
from .minkresnet import minkresnet_forward
from .resnet2d import resnet_forward
from .sparse import voxelize

PRUNE_BUDGET = {"multiview": 100000, "continuous": 20000}


@dataclass
class DetectorConfig:
    mode: str = "multiview"
    voxel_size: float = 0.01
    nms_pre: int = 1000
    score_thr: float = 0.01
    iou_thr: float = 0.5

    @property
    def prune_budget(self) -> int:
        return PRUNE_BUDGET[self.mode]


@dataclass
class Detections:
    boxes: np.ndarray              # [K, 9] official: pitch and roll set to 0
    boxes_unzeroed: np.ndarray     # [K, 9] the same boxes with the decoded pitch and roll
    labels: np.ndarray             # [K] int
    scores: np.ndarray             # [K] float32
    latency_ms: Dict[str, float] = field(default_factory=dict)


def _empty(latency=None) -> Detections:
    z = np.zeros((0, 9), dtype=np.float32)
    return Detections(z, z.copy(), np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.float32),
                      latency or {})


def top_rows(max_scores: torch.Tensor, k: int) -> torch.Tensor:
    """nms_pre: all rows in order if N <= k, else the k best by descending score (stable)."""
    if len(max_scores) <= k:
        return torch.arange(len(max_scores))
    return torch.sort(max_scores, descending=True, stable=True).indices[:k]


def image_features(p: Params, images: torch.Tensor, chunk: int = 4, dump: Dumper = None,
                   view_names: List[str] = None) -> List[torch.Tensor]:
    """ResNet stage maps of every view, [V, C_l, H_l, W_l] per level (views in chunks)."""
    levels = None
    for start in range(0, len(images), chunk):
        outs = resnet_forward(images[start:start + chunk], p)
        levels = [[o] for o in outs] if levels is None else [a + [o] for a, o in zip(levels, outs)]
    maps = [torch.cat(l) for l in levels]
    if dump:
        for v in range(len(images)):
            d = dump.sub(view_names[v])
            d.save("image_input", images[v])
            for l, m in enumerate(maps):
                d.save(f"image_level{l}", m[v])
    return maps


def encode_scene(p: Params, points: torch.Tensor, image_maps: List[torch.Tensor], proj: torch.Tensor,
                 scale: torch.Tensor, voxel_size: float, dump: Dumper, times: Dict[str, float]):
    """Points -> MinkResNet34 levels fused with the views' image features (sparse channels first).

    The part shared by the detector and the grounder; returns the four fused SparseTensors and
    adds the milliseconds of `backbone3d` and `fusion` to `times` (dump writing excluded).
    """
    def clock():
        return time.perf_counter() - dump.seconds

    t0 = clock()
    x = voxelize(points, voxel_size)
    dump.save("input_coords", x.coords)
    dump.save("input_feats", x.feats)
    levels = minkresnet_forward(x, p)
    t1 = clock()
    fused = []
    for l, lv in enumerate(levels):
        img, count, _ = sample_views(lv.coords, image_maps[l], proj, scale, voxel_size)
        fused.append(lv.with_feats(torch.cat([lv.feats, img], dim=1)))
        dump.save(f"sparse_level{l}_coords", lv.coords)
        dump.save(f"sparse_level{l}_feats", lv.feats)
        dump.save(f"image_level{l}_feats", img)
        dump.save(f"image_level{l}_count", count)
        dump.save(f"fused_level{l}_feats", fused[-1].feats)
    times["backbone3d"] = (t1 - t0) * 1e3
    times["fusion"] = (clock() - t1) * 1e3
    return fused


class Detector:
    def __init__(self, state_dict, config: DetectorConfig):
        self.p = Params(state_dict)
        self.cfg = config
        self.dims = detection_dims(self.p)

    def image_features(self, images: torch.Tensor, chunk: int = 4, dump: Dumper = None,
                       view_names: List[str] = None) -> List[torch.Tensor]:
        return image_features(self.p, images, chunk, dump, view_names)

    def run(self, points: torch.Tensor, image_maps: List[torch.Tensor], proj: torch.Tensor,
            scale: torch.Tensor, dump: Dumper = None) -> Detections:
        """points float32 [N, 3] (axis-aligned, metres); image_maps / proj / scale per view."""
        dump = dump or Dumper(None)
        cfg = self.cfg
        t = {}

        def clock():
            """Seconds so far, without the time spent writing dumps."""
            return time.perf_counter() - dump.seconds

        t0 = clock()
        dump.save("points", points)
        if len(points) == 0:
            return _empty({"total": 0.0})
        fused = encode_scene(self.p, points, image_maps, proj, scale, cfg.voxel_size, dump, t)
        t2 = clock()

        def hook(name, value):
            if isinstance(value, torch.Tensor):
                dump.save(f"head_{name}", value)
            else:
                if not name.endswith("_out"):           # out_block keeps x's coordinates
                    dump.save(f"head_{name}_coords", value.coords)
                dump.save(f"head_{name}_feats", value.feats)

        outs = head_forward(fused, self.p, cfg.prune_budget, hook if dump else None)
        t3 = clock()
        t["head"] = (t3 - t2) * 1e3

        all_boxes, all_scores, all_level, all_row = [], [], [], []
        for l, o in enumerate(outs):
            dump.save(f"head_level{l}_coords", o.coords)
            dump.save(f"head_level{l}_center", o.center)
            dump.save(f"head_level{l}_reg", o.reg)
            dump.save(f"head_level{l}_cls", o.cls)
            dump.save(f"head_level{l}_bbox_pred", o.bbox_pred)
            scores = o.cls.sigmoid() * o.center.sigmoid()
            ids = top_rows(scores.max(dim=1).values, cfg.nms_pre)
            anchors = o.coords.to(torch.int32)[ids] * cfg.voxel_size
            all_boxes.append(decode_boxes(anchors, o.bbox_pred[ids]))
            all_scores.append(scores[ids])
            all_level.append(torch.full((len(ids),), l, dtype=torch.int32))
            all_row.append(ids.to(torch.int32))
        boxes = torch.cat(all_boxes)
        scores = torch.cat(all_scores)
        dump.save("prenms_boxes", boxes)
        dump.save("prenms_scores", scores)
        dump.save("prenms_level", torch.cat(all_level))
        dump.save("prenms_row", torch.cat(all_row))

        idx, labels, kept_scores = multiclass_nms(boxes[:, :7].numpy(), scores.numpy(),
                                                  cfg.score_thr, cfg.iou_thr)
        full = boxes.numpy()[idx]
        official = full.copy()
        official[:, 7:9] = 0.0
        t4 = clock()
        t["nms"] = (t4 - t3) * 1e3
        t["total"] = (t4 - t0) * 1e3
        dump.save("boxes", official)
        dump.save("boxes_unzeroed", full)
        dump.save("labels", labels)
        dump.save("scores", kept_scores)
        dump.save("candidate_index", idx)
        return Detections(official, full, labels, kept_scores.astype(np.float32), t)
