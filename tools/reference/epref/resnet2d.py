"""mmdet ResNet (depth 50, pytorch style, BN in eval mode) on official `backbone.` keys.

Stem conv 7x7 s2 p3 + BN + ReLU + max pool 3x3 s2 p1, then Bottleneck stages with strides
(1, 2, 2, 2) on the 3x3 conv; outputs are the four stage maps. Widths and block counts come from
the tensors (base 16 officially, 64 for the torchvision width).
"""
from typing import Callable, List, Optional

import torch
import torch.nn.functional as F

from .checkpoint import Params

STAGE_STRIDES = (1, 2, 2, 2)
Hook = Optional[Callable[[str, torch.Tensor], None]]


def _bn(x: torch.Tensor, p: Params, prefix: str) -> torch.Tensor:
    b = p.bn(prefix)
    return F.batch_norm(x, b["running_mean"], b["running_var"], b["weight"], b["bias"],
                        training=False, eps=1e-5)


def bottleneck(x: torch.Tensor, p: Params, prefix: str, stride: int) -> torch.Tensor:
    out = torch.relu(_bn(F.conv2d(x, p[prefix + ".conv1.weight"]), p, prefix + ".bn1"))
    out = torch.relu(_bn(F.conv2d(out, p[prefix + ".conv2.weight"], stride=stride, padding=1),
                         p, prefix + ".bn2"))
    out = _bn(F.conv2d(out, p[prefix + ".conv3.weight"]), p, prefix + ".bn3")
    if p.has(prefix + ".downsample.0.weight"):
        identity = _bn(F.conv2d(x, p[prefix + ".downsample.0.weight"], stride=stride), p,
                       prefix + ".downsample.1")
    else:
        identity = x
    return torch.relu(out + identity)


def resnet_forward(img: torch.Tensor, p: Params, prefix: str = "backbone",
                   hook: Hook = None) -> List[torch.Tensor]:
    """img: float32 [V, 3, H, W] normalised RGB -> the 4 stage maps [V, C_l, H/4/2^l, W/4/2^l]."""
    x = torch.relu(_bn(F.conv2d(img, p[prefix + ".conv1.weight"], stride=2, padding=3), p,
                       prefix + ".bn1"))
    x = F.max_pool2d(x, kernel_size=3, stride=2, padding=1)
    if hook:
        hook("stem", x)
    outs = []
    for s, stride in enumerate(STAGE_STRIDES, start=1):
        b = 0
        while p.has(f"{prefix}.layer{s}.{b}.conv1.weight"):
            x = bottleneck(x, p, f"{prefix}.layer{s}.{b}", stride if b == 0 else 1)
            if hook:
                hook(f"layer{s}.{b}", x)
            b += 1
        outs.append(x)
    return outs
