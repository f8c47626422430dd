"""The functional ResNet50 (mmdet, pytorch style, BN eval) against torch.nn modules built
independently from the same official keys, at tiny width."""
import unittest

import numpy as np
import torch
from torch import nn

import refcase
from epref.checkpoint import Params
from epref.resnet2d import resnet_forward


def bn(sd, prefix):
    m = nn.BatchNorm2d(sd[prefix + ".weight"].numel())
    for name in ("weight", "bias", "running_mean", "running_var"):
        getattr(m, name).data.copy_(sd[f"{prefix}.{name}"])
    return m.eval()


def conv(sd, key, stride=1, padding=0):
    w = sd[key]
    m = nn.Conv2d(w.shape[1], w.shape[0], w.shape[2], stride, padding, bias=False)
    m.weight.data.copy_(w)
    return m


class Block(nn.Module):
    def __init__(self, sd, pre, stride):
        super().__init__()
        self.c1, self.b1 = conv(sd, pre + ".conv1.weight"), bn(sd, pre + ".bn1")
        self.c2, self.b2 = conv(sd, pre + ".conv2.weight", stride, 1), bn(sd, pre + ".bn2")
        self.c3, self.b3 = conv(sd, pre + ".conv3.weight"), bn(sd, pre + ".bn3")
        self.down = (nn.Sequential(conv(sd, pre + ".downsample.0.weight", stride),
                                   bn(sd, pre + ".downsample.1"))
                     if pre + ".downsample.0.weight" in sd else nn.Identity())

    def forward(self, x):
        y = torch.relu(self.b1(self.c1(x)))
        y = torch.relu(self.b2(self.c2(y)))
        return torch.relu(self.b3(self.c3(y)) + self.down(x))


class ResNet(unittest.TestCase):
    def test_matches_modules(self):
        sd = refcase.tiny_state_dict(3)
        x = torch.randn(2, 3, 96, 64)
        got = resnet_forward(x, Params(sd))
        y = nn.Sequential(conv(sd, "backbone.conv1.weight", 2, 3), bn(sd, "backbone.bn1"),
                          nn.ReLU(), nn.MaxPool2d(3, 2, 1)).eval()(x)
        blocks = (3, 4, 6, 3)
        for s in range(4):
            for b in range(blocks[s]):
                y = Block(sd, f"backbone.layer{s + 1}.{b}", 2 if (b == 0 and s > 0) else 1).eval()(y)
            self.assertEqual(tuple(got[s].shape), (2, 8 << s, 24 >> s, 16 >> s))
            np.testing.assert_allclose(got[s].detach().numpy(), y.detach().numpy(), rtol=1e-5, atol=1e-5)


if __name__ == "__main__":
    with torch.no_grad():
        refcase.main()
