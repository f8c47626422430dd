"""MinkResNet34 (EmbodiedScan backbone_3d) on official state_dict keys.

conv1 3^3 s2 -> instance norm -> ReLU -> max pool 2 -> 4 stages of BasicBlocks, first block
stride 2 with a 1x1 stride-2 downsample. Widths and block counts come from the tensors.
"""
from typing import Callable, Dict, List, Optional

import torch

from . import sparse_ops as ops
from .checkpoint import Params
from .sparse import SparseTensor

Hook = Optional[Callable[[str, SparseTensor], None]]


def _bn(p: Params, prefix: str) -> dict:
    return p.bn(prefix + ".bn")


def basic_block(x: SparseTensor, p: Params, prefix: str, stride: int) -> SparseTensor:
    has_down = p.has(prefix + ".downsample.0.kernel")
    out = ops.conv(x, p[prefix + ".conv1.kernel"], stride)
    out = out.with_feats(torch.relu(ops.batch_norm(out.feats, _bn(p, prefix + ".norm1"))))
    out = out.with_feats(ops.batch_norm(ops.conv(out, p[prefix + ".conv2.kernel"]).feats,
                                        _bn(p, prefix + ".norm2")))
    if has_down:
        # same strided map as conv1 (ME reuses it), so the residual is row-aligned
        down = ops.conv(x, p[prefix + ".downsample.0.kernel"], stride, out=out)
        residual = ops.batch_norm(down.feats, _bn(p, prefix + ".downsample.1"))
    else:
        if stride != 1:
            raise ValueError(f"{prefix}: a strided block needs a downsample")
        residual = x.feats
    return out.with_feats(torch.relu(out.feats + residual))


def stage_blocks(p: Params, prefix: str) -> Dict[int, int]:
    """{stage: number of blocks}, read from the keys."""
    counts = {}
    for key in p.keys(prefix + ".layer"):
        parts = key[len(prefix) + 1:].split(".")
        stage, block = int(parts[0][len("layer"):]), int(parts[1])
        counts[stage] = max(counts.get(stage, 0), block + 1)
    return dict(sorted(counts.items()))


def minkresnet_forward(x: SparseTensor, p: Params, prefix: str = "backbone_3d",
                       hook: Hook = None) -> List[SparseTensor]:
    """The four stage outputs (strides 8, 16, 32, 64 for stride-1 input)."""
    x = ops.conv(x, p[prefix + ".conv1.kernel"], 2)
    f = ops.instance_norm(x.feats, p[prefix + ".norm1.weight"], p[prefix + ".norm1.bias"])
    x = ops.max_pool(x.with_feats(torch.relu(f)))
    if hook:
        hook("stem", x)
    outs = []
    for stage, blocks in stage_blocks(p, prefix).items():
        for b in range(blocks):
            x = basic_block(x, p, f"{prefix}.layer{stage}.{b}", 2 if b == 0 else 1)
            if hook:
                hook(f"layer{stage}.{b}", x)
        outs.append(x)
    return outs
