"""The EmbodiedScan occupancy network (mv-occ / cont-occ) for one answer, every tensor dumped.

  views -> ResNet-50 -> FPN P2 (stride 4) -> nearest samples at the 40x40x16 grid's cell centres,
           summed over all views, divided by the strictly valid views (official quirk kept)
  points -> range filter (strict, skipped below 100 points) -> 2.5 mm voxels offset by the
           range's min corner, clamped -> MinkResNet-34 -> level 3 (16 cm) densified
  [image, points] (C, X, Y, Z) -> IndoorImVoxelNeck -> out_block_0 -> 1x1 occupancy conv
           (level 0) -> argmax over 81 classes (0 = empty)

Official keys, batch norms unfolded (eval mode). Shapes and the grid come from the checkpoint
and the constants below (models/occupancy.json has the same values); tools/reference/NOTES.md
section 9 lists what was checked and the deliberate differences.
"""
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np
import torch
import torch.nn.functional as F

from .checkpoint import Params
from .dump import Dumper
from .fusion import sample_points
from .minkresnet import minkresnet_forward
from .resnet2d import resnet_forward
from .sparse import SparseTensor, coord_keys, unique_first

N_VOXELS = (40, 40, 16)                               # x, y, z cells
POINT_CLOUD_RANGE = (-3.2, -3.2, -0.78, 3.2, 3.2, 1.78)
PRIOR_RANGE = (-3.2, -3.2, -1.28, 3.2, 3.2, 1.28)     # the prior generator's range
GRID_ORIGIN = (0.0, 0.0, 0.5)                         # depth2img['origin'], added to the priors
VOXEL_STRIDE = 64                                     # MinkResNet's total stride
RANGE_FILTER_MIN_POINTS = 100                         # PointsRangeFilter keeps all below this
SCENE_POINT_BUDGET = 100000                           # mv-occ PointSample
BN_EPS = 1e-5


def sparse_voxel_size() -> float:
    """(prior range extent / cells / 64) per axis, the same float32 0.0025 on all three."""
    sizes = [(PRIOR_RANGE[a + 3] - PRIOR_RANGE[a]) / N_VOXELS[a] / VOXEL_STRIDE for a in range(3)]
    f32 = {float(np.float32(s)) for s in sizes}
    assert len(f32) == 1
    return f32.pop()


def grid_centres() -> torch.Tensor:
    """float32 [X, Y, Z, 3]: cell centres lo + (hi - lo) (i + 1/2) / n + origin per axis.

    Computed in float64 and rounded once (NOTES.md 9.2): the official torch.linspace + half-step
    shift in float32 is within one float32 ulp at 3.2 (2.4e-7 m) of these, its rounding depending on
    the device's vector width.
    """
    axes = []
    for a in range(3):
        lo, hi, n = PRIOR_RANGE[a], PRIOR_RANGE[a + 3], N_VOXELS[a]
        i = np.arange(n, dtype=np.float64)
        axes.append((lo + (hi - lo) * (i + 0.5) / n + GRID_ORIGIN[a]).astype(np.float32))
    gx, gy, gz = np.meshgrid(*axes, indexing="ij")
    return torch.from_numpy(np.stack([gx, gy, gz], axis=-1))


def grid_points() -> torch.Tensor:
    """The centres as the official flattened list [Z * Y * X, 3] (x fastest, z slowest)."""
    return grid_centres().permute(2, 1, 0, 3).reshape(-1, 3).contiguous()


def range_filter(points: np.ndarray) -> np.ndarray:
    """Strictly inside POINT_CLOUD_RANGE (float32 comparisons); all points if fewer than 100."""
    p = torch.from_numpy(np.ascontiguousarray(points, dtype=np.float32))
    r = POINT_CLOUD_RANGE
    keep = ((p[:, 0] > r[0]) & (p[:, 1] > r[1]) & (p[:, 2] > r[2])
            & (p[:, 0] < r[3]) & (p[:, 1] < r[4]) & (p[:, 2] < r[5]))
    if int(keep.sum()) < RANGE_FILTER_MIN_POINTS:
        return points
    return points[keep.numpy()]


def in_range_mask(points: np.ndarray) -> np.ndarray:
    p = torch.from_numpy(np.ascontiguousarray(points, dtype=np.float32))
    r = POINT_CLOUD_RANGE
    return (((p[:, 0] > r[0]) & (p[:, 1] > r[1]) & (p[:, 2] > r[2])
             & (p[:, 0] < r[3]) & (p[:, 1] < r[4]) & (p[:, 2] < r[5]))).numpy()


def voxelize_grid(points: torch.Tensor) -> SparseTensor:
    """c = floor((p - range min) / 0.0025) in float32, clamped to the grid's 2.5 mm extent;
    one row per distinct voxel in first-occurrence order, its feature that point's xyz."""
    pts = points.to(torch.float32)
    lo = torch.tensor(POINT_CLOUD_RANGE[:3], dtype=torch.float32)
    v = torch.tensor([sparse_voxel_size()] * 3, dtype=torch.float32)
    coords = torch.floor((pts - lo) / v).to(torch.int64)
    hi = torch.tensor([n * VOXEL_STRIDE - 1 for n in N_VOXELS], dtype=torch.int64)
    coords = torch.minimum(torch.maximum(coords, torch.zeros(3, dtype=torch.int64)), hi)
    first = unique_first(coord_keys(coords))
    return SparseTensor(coords[first], pts[first].clone(), 1)


def densify(x: SparseTensor) -> torch.Tensor:
    """Level 3 (stride 64) rows -> float32 [C, X, Y, Z], empty cells 0."""
    c = x.feats.shape[1]
    vol = torch.zeros((c,) + N_VOXELS, dtype=torch.float32)
    if len(x):
        cell = torch.div(x.coords, VOXEL_STRIDE, rounding_mode="floor")
        vol[:, cell[:, 0], cell[:, 1], cell[:, 2]] = x.feats.t()
    return vol


def fpn_p2(levels: List[torch.Tensor], p: Params, prefix: str = "neck") -> torch.Tensor:
    """mmdet FPN output 0: 1x1 laterals, top-down nearest upsampling (to the finer size) and
    add, then the 3x3 fpn_convs.0. Levels [V, C_l, H_l, W_l] -> [V, F, H_0, W_0]."""
    lat = [F.conv2d(x, p[f"{prefix}.lateral_convs.{i}.conv.weight"], p[f"{prefix}.lateral_convs.{i}.conv.bias"])
           for i, x in enumerate(levels)]
    for i in range(len(lat) - 1, 0, -1):
        lat[i - 1] = lat[i - 1] + F.interpolate(lat[i], size=lat[i - 1].shape[2:], mode="nearest")
    return F.conv2d(lat[0], p[f"{prefix}.fpn_convs.0.conv.weight"], p[f"{prefix}.fpn_convs.0.conv.bias"], padding=1)


def _bn3d(x: torch.Tensor, p: Params, prefix: str) -> torch.Tensor:
    b = p.bn(prefix)
    return F.batch_norm(x, b["running_mean"], b["running_var"], b["weight"], b["bias"],
                        training=False, eps=BN_EPS)


def res_module(x: torch.Tensor, p: Params, prefix: str, stride: int) -> torch.Tensor:
    """conv3 (stride) BN ReLU conv3 BN, + identity or (k1 stride-2 conv + BN), ReLU."""
    out = torch.relu(_bn3d(F.conv3d(x, p[prefix + ".conv1.weight"], stride=stride, padding=1), p, prefix + ".norm1"))
    out = _bn3d(F.conv3d(out, p[prefix + ".conv2.weight"], padding=1), p, prefix + ".norm2")
    if stride != 1:
        identity = _bn3d(F.conv3d(x, p[prefix + ".downsample.0.weight"], stride=stride), p, prefix + ".downsample.1")
    else:
        identity = x
    return torch.relu(out + identity)


def up_block(x: torch.Tensor, p: Params, prefix: str) -> torch.Tensor:
    """ConvTranspose3d k2 s2, BN, ReLU, conv3, BN, ReLU."""
    x = torch.relu(_bn3d(F.conv_transpose3d(x, p[prefix + ".0.weight"], stride=2), p, prefix + ".1"))
    return torch.relu(_bn3d(F.conv3d(x, p[prefix + ".3.weight"], padding=1), p, prefix + ".4"))


def neck_levels(p: Params, prefix: str = "neck_3d") -> int:
    n = 0
    while p.has(f"{prefix}.down_layer_{n}.0.conv1.weight"):
        n += 1
    return n


def neck_forward(x: torch.Tensor, p: Params, prefix: str = "neck_3d", hook=None) -> torch.Tensor:
    """IndoorImVoxelNeck ([C, X, Y, Z] in) -> out_block_0 output [128, X, Y, Z].

    down_layer_i: ResModule(stride 1 at i = 0, else 2; n_blocks each); top-down from the
    coarsest: y_i = x_i + up_block_{i+1}(y_{i+1}) (no activation after the sum); only
    out_block_0 is computed (levels 1, 2 feed training losses only).
    """
    hook = hook or (lambda name, t: None)
    n = neck_levels(p, prefix)
    x = x[None]
    downs = []
    for i in range(n):
        b = 0
        while p.has(f"{prefix}.down_layer_{i}.{b}.conv1.weight"):
            x = res_module(x, p, f"{prefix}.down_layer_{i}.{b}", 2 if (i > 0 and b == 0) else 1)
            b += 1
        downs.append(x)
        hook(f"neck_x{i}", x[0])
    y = downs[-1]
    for i in range(n - 2, -1, -1):
        up = up_block(y, p, f"{prefix}.up_block_{i + 1}")
        hook(f"neck_up{i + 1}", up[0])
        y = downs[i] + up
        hook(f"neck_y{i}", y[0])
    out = torch.relu(_bn3d(F.conv3d(y, p[f"{prefix}.out_block_0.0.weight"], padding=1), p, f"{prefix}.out_block_0.1"))
    return out[0]


def occupancy_dims(p: Params) -> dict:
    return {
        "fpn_channels": p.sd["neck.lateral_convs.0.conv.weight"].shape[0],
        "point_channels": p.sd["neck_3d.down_layer_0.0.conv1.weight"].shape[1]
        - p.sd["neck.lateral_convs.0.conv.weight"].shape[0],
        "neck_in": p.sd["neck_3d.down_layer_0.0.conv1.weight"].shape[1],
        "neck_out": p.sd["neck_3d.out_block_0.0.weight"].shape[0],
        "num_classes": p.sd["bbox_head.occ.0.weight"].shape[0],
    }


@dataclass
class Occupancy:
    labels: np.ndarray                 # uint8 [X, Y, Z]
    latency_ms: Dict[str, float] = field(default_factory=dict)
    num_points: int = 0


class OccupancyNet:
    def __init__(self, state_dict):
        self.p = Params(state_dict)
        self.dims = occupancy_dims(self.p)
        self.points = grid_points()

    def image_features(self, images: torch.Tensor, dump: Dumper = None, view_names=None,
                       chunk: int = 2) -> torch.Tensor:
        """FPN P2 of every view [V, F, 120, 120] (views in chunks)."""
        out = []
        for start in range(0, len(images), chunk):
            levels = resnet_forward(images[start:start + chunk], self.p)
            p2 = fpn_p2(levels, self.p)
            out.append(p2)
            if dump:
                for j in range(len(p2)):
                    d = dump.sub(view_names[start + j])
                    d.save("image_input", images[start + j])
                    for l, m in enumerate(levels):
                        d.save(f"image_level{l}", m[j])
                    d.save("fpn_p2", p2[j])
        return torch.cat(out)

    def image_volume(self, p2: torch.Tensor, proj: torch.Tensor, scale: torch.Tensor):
        """(F_img [F, X, Y, Z], valid-view counts int32 [X, Y, Z]) over the given views."""
        feats, count, _ = sample_points(self.points, p2, proj, scale)
        X, Y, Z = N_VOXELS
        vol = feats.reshape(Z, Y, X, -1).permute(3, 2, 1, 0).contiguous()
        return vol, count.reshape(Z, Y, X).permute(2, 1, 0).contiguous()

    def run(self, points: np.ndarray, p2: torch.Tensor, proj: torch.Tensor, scale: torch.Tensor,
            dump: Dumper = None) -> Occupancy:
        """points: the answer's cloud after the range filter (float32 [N, 3], axis-aligned)."""
        dump = dump or Dumper(None)
        t = {}

        def clock():
            return time.perf_counter() - dump.seconds

        t0 = clock()
        img_vol, count = self.image_volume(p2, proj, scale)
        dump.save("grid_centres", grid_centres())
        dump.save("image_volume", img_vol)
        dump.save("image_count", count)
        t1 = clock()
        t["fusion"] = (t1 - t0) * 1e3
        pts = torch.from_numpy(np.ascontiguousarray(points, dtype=np.float32))
        dump.save("points", pts)
        point_channels = self.dims["point_channels"]
        if len(pts):
            x = voxelize_grid(pts)
            dump.save("input_coords", x.coords)
            dump.save("input_feats", x.feats)
            levels = minkresnet_forward(x, self.p)
            for l, lv in enumerate(levels):
                dump.save(f"sparse_level{l}_coords", lv.coords)
                dump.save(f"sparse_level{l}_feats", lv.feats)
            pt_vol = densify(levels[-1])
        else:
            pt_vol = torch.zeros((point_channels,) + N_VOXELS, dtype=torch.float32)
        dump.save("point_volume", pt_vol)
        t2 = clock()
        t["backbone3d"] = (t2 - t1) * 1e3
        volume = torch.cat([img_vol, pt_vol], dim=0)             # [image, points]
        dump.save("neck_input", volume)
        out0 = neck_forward(volume, self.p, hook=dump.save if dump else None)
        dump.save("neck_out0", out0)
        t3 = clock()
        t["neck"] = (t3 - t2) * 1e3
        logits = F.conv3d(out0[None], self.p["bbox_head.occ.0.weight"])[0]
        labels = torch.argmax(logits, dim=0).to(torch.uint8)   # = argmax(softmax)
        t4 = clock()
        t["head"] = (t4 - t3) * 1e3
        t["total"] = (t4 - t0) * 1e3
        dump.save("occ_logits", logits)
        dump.save("occ_labels", labels.to(torch.int32))
        return Occupancy(labels.numpy(), t, len(pts))
