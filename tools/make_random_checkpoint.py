#!/usr/bin/env python3
"""Writes a seeded random checkpoint in the official EmbodiedScan key layout.

  python3 tools/make_random_checkpoint.py --kind detection|occupancy|grounding \
      --width full|tiny --seed N --out X.pth

The result is an mmengine-style dict {'meta': {...}, 'state_dict': {...}} with every official
key and shape (models/<kind>.json, variant 'official' for full or 'tiny'). The values are chosen
so that tests of the reference and the runtime are meaningful:
  * batch-norm statistics and affine parameters are random, never identity (a wrong fold shows);
  * convolutions use He-style scaling per fan-in (sparse 3x3x3 kernels count about 9 present
    neighbours, the typical surface occupancy), the last conv of every residual branch is
    scaled down, so activations stay O(1) through the deep networks;
  * classification biases sit at the official prior -log(99) ~ -4.595 (0.01);
  * LayerNorms and the last regression layers are random (the official init leaves them at
    identity / zero, which would hide bugs).
Each tensor has its own generator seeded from (seed, key), so values do not depend on order.
"""

import argparse
import math
import os
import sys
import zlib

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import model_defs as md  # noqa: E402

PRIOR = -math.log(99.0)  # bias_init_with_prob(0.01)


def generator(seed: int, key: str) -> torch.Generator:
    g = torch.Generator()
    g.manual_seed((seed * 1000003 + zlib.crc32(key.encode("utf-8"))) % (2 ** 63))
    return g


def normal(g, shape, std, mean=0.0):
    return torch.randn(shape, generator=g, dtype=torch.float32) * std + mean


def uniform(g, shape, lo, hi):
    return torch.rand(shape, generator=g, dtype=torch.float32) * (hi - lo) + lo


def conv_fan_in(e: md.Conv) -> int:
    if e.fan_in is not None:
        return e.fan_in
    s = e.shape
    if e.layout == "dense":
        return s[1] * math.prod(s[2:])
    if e.layout == "dense_t":
        return s[0]  # each output sees one kernel tap per input channel (stride = kernel)
    if e.layout == "me":
        return s[-2]
    return s[1] * (s[2] if len(s) > 2 else 1)  # linear, conv1d


def conv_weight(e: md.Conv, g) -> torch.Tensor:
    fan = max(1, conv_fan_in(e))
    std = {"he": math.sqrt(2.0 / fan), "residual": 0.5 * math.sqrt(2.0 / fan), "linear": math.sqrt(1.0 / fan),
           "small": 0.01, "reg": 0.5 * math.sqrt(1.0 / fan)}[e.init]
    return normal(g, e.shape, std)


def batch_norm(prefix: str, c: int, seed: int, residual: bool) -> dict:
    g = generator(seed, prefix)
    lo, hi = (0.2, 0.5) if residual else (0.6, 1.4)  # the last BN of a residual branch stays small
    return {
        prefix + ".weight": uniform(g, (c,), lo, hi),
        prefix + ".bias": normal(g, (c,), 0.1),
        prefix + ".running_mean": normal(g, (c,), 0.1),
        prefix + ".running_var": uniform(g, (c,), 0.5, 1.5),
        prefix + ".num_batches_tracked": torch.tensor(1000, dtype=torch.int64),
    }


def param_value(e: md.Param, g) -> torch.Tensor:
    s = e.shape
    if e.init == "ln_weight":
        return uniform(g, s, 0.6, 1.4)
    if e.init == "ln_bias":
        return normal(g, s, 0.1)
    if e.init == "embedding":
        return normal(g, s, 0.5)
    if e.init == "scale":
        return uniform(g, s, 0.6, 1.0)
    if e.init == "prior":
        return torch.full(s, PRIOR, dtype=torch.float32)
    if e.init == "bias":
        return normal(g, s, 0.05)
    if e.init == "linear":
        return normal(g, s, math.sqrt(1.0 / max(1, s[-1])))
    return normal(g, s, 0.1)


def random_state_dict(kind: str, h: dict, seed: int, log=None) -> dict:
    sd = {}
    entries = md.layout(kind, h)
    for n, e in enumerate(entries):
        if log and n % 50 == 0:
            log(f"  {n}/{len(entries)} layers")
        if isinstance(e, md.Ignored):
            continue
        if isinstance(e, md.Param) and e.alias_of is not None:
            sd[e.key] = sd[e.alias_of]  # the official head shares one module
            continue
        g = generator(seed, e.key)
        if isinstance(e, md.Conv):
            sd[e.key] = conv_weight(e, g)
            if e.bias:
                shape = e.bias_ckpt_shape()
                sd[e.bias_key] = (torch.full(shape, PRIOR, dtype=torch.float32) if e.bias_init == "prior"
                                  else normal(g, shape, 0.1))
            if e.bn:
                sd.update(batch_norm(e.bn, e.out_channels, seed, e.init == "residual"))
        else:
            sd[e.key] = param_value(e, g)
    return sd


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kind", required=True, choices=md.KINDS)
    ap.add_argument("--width", required=True, choices=("full", "tiny"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    variant = "official" if args.width == "full" else "tiny"
    h = md.variant_hyper(args.kind, variant)
    defn = md.load_definition(args.kind)
    log = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    log(f"make_random_checkpoint: {args.kind}/{variant}, seed {args.seed}")
    sd = random_state_dict(args.kind, h, args.seed, log)
    n_params = sum(v.numel() for k, v in sd.items() if v.is_floating_point())
    classes = defn["class_names"][1:] if args.kind == "occupancy" else defn["class_names"]
    ckpt = {"meta": {"note": "seeded random weights in the official layout, for tests",
                     "kind": args.kind, "variant": variant, "seed": args.seed,
                     "dataset_meta": {"classes": classes}},
            "state_dict": sd}
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    torch.save(ckpt, args.out)
    log(f"make_random_checkpoint: wrote {args.out}: {len(sd)} keys, {n_params / 1e6:.2f} M parameters")
    return 0


if __name__ == "__main__":
    sys.exit(main())
