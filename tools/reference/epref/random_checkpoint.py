"""Seeded random detection state_dicts in the official key layout (spec section 6).

For the reference's own tests and scripts: every official key and shape (widths scaled for
`tiny`), batch-norm statistics and affine parameters random (never identity), He-scaled
kernels with small residual-branch BNs so activations stay O(1), the classification bias at
the official prior -log(99), and class/centerness kernels wide enough that a random detector
scores some boxes above the 0.01 threshold.
"""
import math
import zlib

import torch

PRIOR = -math.log(99.0)
WIDTHS = {
    # ResNet base, MinkResNet stem and stage widths, head out_channels
    "full": dict(resnet_base=16, mink_stem=64, mink=(64, 128, 256, 512), head=128),
    "tiny": dict(resnet_base=2, mink_stem=8, mink=(8, 16, 32, 64), head=16),
}
RESNET_BLOCKS = (3, 4, 6, 3)
MINK_BLOCKS = (3, 4, 6, 3)


class _Gen:
    def __init__(self, seed: int):
        self.seed = seed

    def for_key(self, key: str) -> torch.Generator:
        g = torch.Generator()
        g.manual_seed((self.seed * 1000003 + zlib.crc32(key.encode())) % (2 ** 63))
        return g

    def normal(self, key, shape, std, mean=0.0):
        return torch.randn(shape, generator=self.for_key(key)) * std + mean

    def uniform(self, key, shape, lo, hi):
        return torch.rand(shape, generator=self.for_key(key)) * (hi - lo) + lo


def _bn(sd, g, prefix, c, residual=False):
    lo, hi = (0.1, 0.3) if residual else (0.6, 1.4)
    sd[prefix + ".weight"] = g.uniform(prefix + ".weight", (c,), lo, hi)
    sd[prefix + ".bias"] = g.normal(prefix + ".bias", (c,), 0.1)
    sd[prefix + ".running_mean"] = g.normal(prefix + ".running_mean", (c,), 0.1)
    sd[prefix + ".running_var"] = g.uniform(prefix + ".running_var", (c,), 0.5, 1.5)
    sd[prefix + ".num_batches_tracked"] = torch.tensor(1000, dtype=torch.int64)


def _dense(sd, g, key, cout, cin, k, gain=2.0):
    sd[key] = g.normal(key, (cout, cin, k, k), math.sqrt(gain / (cin * k * k)))


def _sparse(sd, g, key, vol, cin, cout, gain=2.0):
    """Scaled for a full kernel neighbourhood: sparse layers shrink a little, never blow up."""
    sd[key] = g.normal(key, (vol, cin, cout), math.sqrt(gain / (cin * vol)))


def resnet_keys(sd, g, base):
    _dense(sd, g, "backbone.conv1.weight", base, 3, 7)
    _bn(sd, g, "backbone.bn1", base)
    cin = base
    for s, blocks in enumerate(RESNET_BLOCKS, start=1):
        planes = base * 2 ** (s - 1)
        for b in range(blocks):
            pre = f"backbone.layer{s}.{b}"
            _dense(sd, g, pre + ".conv1.weight", planes, cin, 1)
            _bn(sd, g, pre + ".bn1", planes)
            _dense(sd, g, pre + ".conv2.weight", planes, planes, 3)
            _bn(sd, g, pre + ".bn2", planes)
            _dense(sd, g, pre + ".conv3.weight", 4 * planes, planes, 1)
            _bn(sd, g, pre + ".bn3", 4 * planes, residual=True)
            if b == 0:
                # the shortcut keeps the scale of its (rectified) input
                _dense(sd, g, pre + ".downsample.0.weight", 4 * planes, cin, 1, gain=1.0)
                _bn(sd, g, pre + ".downsample.1", 4 * planes)
            cin = 4 * planes
    return [base * 4 * 2 ** s for s in range(4)]


def mink_keys(sd, g, stem, widths):
    _sparse(sd, g, "backbone_3d.conv1.kernel", 27, 3, stem)
    sd["backbone_3d.norm1.weight"] = g.uniform("backbone_3d.norm1.weight", (1, stem), 0.6, 1.4)
    sd["backbone_3d.norm1.bias"] = g.normal("backbone_3d.norm1.bias", (1, stem), 0.1)
    cin = stem
    for s, (blocks, planes) in enumerate(zip(MINK_BLOCKS, widths), start=1):
        for b in range(blocks):
            pre = f"backbone_3d.layer{s}.{b}"
            _sparse(sd, g, pre + ".conv1.kernel", 27, cin, planes)
            _bn(sd, g, pre + ".norm1.bn", planes)
            _sparse(sd, g, pre + ".conv2.kernel", 27, planes, planes)
            _bn(sd, g, pre + ".norm2.bn", planes, residual=True)
            if b == 0:
                _sparse(sd, g, pre + ".downsample.0.kernel", 1, cin, planes)
                _bn(sd, g, pre + ".downsample.1.bn", planes)
            cin = planes


def head_keys(sd, g, fused, out, num_classes, num_reg=12):
    for i, cin in enumerate(fused):
        if i > 0:
            pre = f"bbox_head.up_block_{i}"
            # one parent per child: the generative kernel's fan-in is Cin
            key = pre + ".0.kernel"
            sd[key] = g.normal(key, (8, cin, fused[i - 1]), math.sqrt(1.0 / cin))
            _bn(sd, g, pre + ".1.bn", fused[i - 1])
            _sparse(sd, g, pre + ".3.kernel", 27, fused[i - 1], fused[i - 1], gain=1.0)
            _bn(sd, g, pre + ".4.bn", fused[i - 1])
        pre = f"bbox_head.out_block_{i}"
        _sparse(sd, g, pre + ".0.kernel", 27, cin, out, gain=1.0)
        _bn(sd, g, pre + ".1.bn", out)
    std = 1.0 / math.sqrt(out)
    sd["bbox_head.conv_center.kernel"] = g.normal("bbox_head.conv_center.kernel", (out, 1), 0.25 * std)
    sd["bbox_head.conv_reg.kernel"] = g.normal("bbox_head.conv_reg.kernel", (out, num_reg), 0.3 * std)
    sd["bbox_head.conv_cls.kernel"] = g.normal("bbox_head.conv_cls.kernel", (out, num_classes),
                                               0.15 * std)
    sd["bbox_head.conv_cls.bias"] = torch.full((1, num_classes), PRIOR)
    for i in range(len(fused)):
        key = f"bbox_head.scales.{i}.scale"
        sd[key] = g.uniform(key, (), 0.6, 1.0)


def detection_state_dict(seed: int = 0, width: str = "tiny", num_classes: int = 284) -> dict:
    w = WIDTHS[width]
    g = _Gen(seed)
    sd = {}
    image_out = resnet_keys(sd, g, w["resnet_base"])
    mink_keys(sd, g, w["mink_stem"], w["mink"])
    fused = [a + b for a, b in zip(w["mink"], image_out)]
    head_keys(sd, g, fused, w["head"], num_classes)
    return sd
