"""FCAF3DHeadRotMat forward at inference: top-down generative upsampling with pruning.

x <- X_3; for level i = 3..0: (i < 3) x <- prune(X_i (+) up_block_{i+1}(x), interpolated coarse
max-class logit); y <- out_block_i(x); centerness / reg / cls on y.
"""
from dataclasses import dataclass
from typing import Callable, List, Optional

import torch
import torch.nn.functional as F

from . import sparse_ops as ops
from .checkpoint import Params
from .gemm import gemm
from .sparse import SparseTensor

Hook = Optional[Callable[[str, object], None]]


@dataclass
class LevelOutput:
    coords: torch.Tensor        # int64 [N, 3] (the pruned x of this level)
    center: torch.Tensor        # [N, 1] centerness logits
    reg: torch.Tensor           # [N, 12] raw conv_reg output
    cls: torch.Tensor           # [N, num_classes] logits (bias included)
    bbox_pred: torch.Tensor     # [N, 12]: clamp(exp(scale * reg[:, :6]), 1e-3), reg[:, 6:]
    stride: int


def _bn_elu(x: SparseTensor, p: Params, prefix: str) -> SparseTensor:
    return x.with_feats(F.elu(ops.batch_norm(x.feats, p.bn(prefix + ".bn"))))


def out_block(x: SparseTensor, p: Params, i: int, prefix: str = "bbox_head") -> SparseTensor:
    pre = f"{prefix}.out_block_{i}"
    return _bn_elu(ops.conv(x, p[pre + ".0.kernel"]), p, pre + ".1")


def up_block(x: SparseTensor, p: Params, i: int, prefix: str = "bbox_head") -> SparseTensor:
    pre = f"{prefix}.up_block_{i}"
    x = _bn_elu(ops.generative_transpose(x, p[pre + ".0.kernel"]), p, pre + ".1")
    return _bn_elu(ops.conv(x, p[pre + ".3.kernel"]), p, pre + ".4")


def predict(y: SparseTensor, p: Params, i: int) -> LevelOutput:
    center = gemm(y.feats, p["bbox_head.conv_center.kernel"])
    cls = gemm(y.feats, p["bbox_head.conv_cls.kernel"])
    cls = cls + p["bbox_head.conv_cls.bias"]
    reg = gemm(y.feats, p["bbox_head.conv_reg.kernel"])
    scale = p[f"bbox_head.scales.{i}.scale"]
    distance = torch.exp(reg[:, :6] * scale).clamp(min=1e-3)
    bbox_pred = torch.cat([distance, reg[:, 6:]], dim=1)
    return LevelOutput(y.coords, center, reg, cls, bbox_pred, y.stride)


def num_levels(p: Params, prefix: str = "bbox_head") -> int:
    n = 0
    while p.has(f"{prefix}.out_block_{n}.0.kernel"):
        n += 1
    return n


def top_down(inputs: List[SparseTensor], p: Params, prefix: str, prune_budget: int,
             predict_level: Callable[[SparseTensor, int], tuple], hook: Hook = None) -> list:
    """The FCAF3D top-down pass shared by the detection head and the grounding neck.

    From the coarsest level: (below the top) up_block of the level above, union with the
    backbone level, prune to `prune_budget` rows by the interpolated coarse prune score; then
    out_block. predict_level(out_block output, level) returns (that level's result, prune score
    [N, 1] for the level below). Results are listed from level 0 (finest) to the coarsest.
    """
    levels = num_levels(p, prefix)
    if levels != len(inputs):
        raise ValueError(f"{prefix} has {levels} levels, got {len(inputs)} inputs")
    outs = [None] * levels
    x = inputs[-1]
    prune_score = None
    for i in range(levels - 1, -1, -1):
        if i < levels - 1:
            up = up_block(x, p, i + 1, prefix)
            x = ops.union_add(inputs[i], up)
            score = ops.interpolate_at(prune_score, x.coords)[:, 0]
            keep = ops.top_k_mask(score, prune_budget)
            if hook:
                hook(f"level{i}_up", up)
                hook(f"level{i}_union", x)
                hook(f"level{i}_prune_score", score)
                hook(f"level{i}_keep", keep)
            x = ops.select_rows(x, keep)
        y = out_block(x, p, i, prefix)
        outs[i], score = predict_level(y, i)
        if hook:
            hook(f"level{i}_out", y)
        prune_score = y.with_feats(score)
    return outs


def head_forward(inputs: List[SparseTensor], p: Params, prune_budget: int,
                 hook: Hook = None) -> List[LevelOutput]:
    """Per-level outputs, listed from level 0 (finest) to the coarsest."""
    def predict_level(y, i):
        out = predict(y, p, i)
        return out, out.cls.max(dim=1, keepdim=True).values

    return top_down(inputs, p, "bbox_head", prune_budget, predict_level, hook)
