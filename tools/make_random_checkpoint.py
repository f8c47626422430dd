#!/usr/bin/env python3
"""Writes a seeded random checkpoint in the official EmbodiedScan key layout.

  python3 tools/make_random_checkpoint.py --kind detection|occupancy|grounding \
      --width full|tiny --seed N --out X.pth

The result is an mmengine-style dict {'meta': {...}, 'state_dict': {...}} with every official
key and shape (tools/model_defs.py from models/<kind>.json, variant 'official' for full or
'tiny'). This is the one generator of the project: the converter tests, the reference's tests
and scripts and the benchmarks all use it (import it, or run it).

The values make tests of the reference and the runtime meaningful:
  * batch-norm statistics and affine parameters are random, never identity (a wrong fold
    shows); running_var > 0;
  * LayerNorms and the last regression layers are random (the official init leaves them at
    identity / zero, which would hide bugs);
  * classification biases sit at the official prior -log(99) ~ -4.595 (0.01);
  * weights are scaled per fan-in so that activations stay O(1) through every part of each
    network at any width: std = out_std / sqrt(fan_in * input_moment), where fan_in counts
    the inputs that typically reach one output (for sparse kernels, the present taps: see
    model_defs.TAPS_*) and input_moment is the second moment of what the layer reads (1 for
    centred inputs, 1/2 after a ReLU, ~0.64 after an ELU). Batch norms are near-neutral
    (E[w^2 / var] ~ 1) and centred (running_mean at the expected mean of the layer's output);
    the last conv and BN of a residual branch, and attention output projections, are scaled
    down so the identity path dominates: deep stages do not grow and tokens stay distinct.
    The prediction layers are scaled so a random detector scores a moderate number of boxes
    above the 0.01 threshold (tools/reference/NOTES.md section 7 has the measured figures).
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

# Second moment of one input of a layer, by what it reads (model_defs.Conv.init).
INPUT_MOMENT = {
    "linear": 1.0,     # centred, unit variance (normalised images, LayerNorm outputs)
    "he": 0.5,         # ReLU of a centred unit-variance pre-activation
    "block": 0.5,      # a residual block's output (rectified)
    "residual": 0.5,
    "fused": 1.0,      # fused image + point features (rectified), plus upsampled ones (ELU)
    "elu": 0.645,      # ELU of N(0, 1)
    "branch": 1.0,
    "center": 0.6,     # prediction layers read ELU (detection) or ReLU (grounding) outputs
    "cls": 0.6,
    "reg": 0.6,
}
# Mean of one input, by what the layer reads. A batch norm after the layer has its running
# mean at the layer's expected output mean (this times the sum of the channel's weights over
# the present taps) plus noise, as after training, so its channels are centred. Otherwise a
# rectified input gives every output channel an offset of random sign, and with few channels
# (tiny widths) many channels are cut to 0 by the next ReLU on every row, hiding errors there.
INPUT_MEAN = {"he": 0.4, "block": 0.4, "residual": 0.4, "fused": 0.4, "elu": 0.16}
# Last conv of a residual branch: output std relative to a plain layer (with its small BN).
RESIDUAL_STD = 0.5
# Attention output projections (text encoder, decoder): random attention mostly averages the
# values, which is the same for every token; at full scale it would make all tokens (queries)
# alike after a few post-LayerNorm layers (rank collapse), so that a wrong position or mask
# would hardly show. At 0.3 the text tokens keep ~40% of their own signal after 12 layers.
BRANCH_STD = 0.3
# Output std of the prediction layers. Centerness and class logits set how many boxes a random
# detector scores above 0.01 (sigmoid(cls) * sigmoid(center), cls around the prior): only the
# tails pass, so the count is steep in these (doubling both gives 5 to 20 times the boxes).
# Regression gives distances exp(scale * reg) of about 0.7..1.4 and varied rotations.
CENTER_STD = 0.11
CLS_STD = 0.11
REG_STD = 0.4
OUTPUT_STD = {"linear": 1.0, "he": 1.0, "block": 1.0, "fused": 1.0, "elu": 1.0,
              "residual": RESIDUAL_STD, "branch": BRANCH_STD,
              "center": CENTER_STD, "cls": CLS_STD, "reg": REG_STD}

# Batch norm: weight U(0.6, 1.4) and running_var U(0.6, 1.6) give E[w^2 / var] ~ 1.03, so a BN
# neither grows nor shrinks its input on average; mean and bias N(0, 0.1). The BN that ends a
# residual branch keeps small weights U(0.2, 0.5) (mmdet starts it at 0).
BN_WEIGHT = (0.6, 1.4)
BN_WEIGHT_RESIDUAL = (0.2, 0.5)
BN_VAR = (0.6, 1.6)


def generator(seed: int, key: str) -> torch.Generator:
    g = torch.Generator()
    g.manual_seed((seed * 1000003 + zlib.crc32(key.encode("utf-8"))) % (2 ** 63))
    return g


def normal(g, shape, std, mean=0.0):
    return torch.randn(shape, generator=g, dtype=torch.float32) * std + mean


def uniform(g, shape, lo, hi):
    return torch.rand(shape, generator=g, dtype=torch.float32) * (hi - lo) + lo


def conv_fan_in(e: md.Conv) -> float:
    """Inputs that typically reach one output of the layer."""
    if e.fan_in is not None:
        return e.fan_in
    s = e.shape
    if e.layout == "dense":
        return s[1] * math.prod(s[2:])
    if e.layout == "dense_t":
        return s[0]  # each output sees one kernel tap per input channel (stride = kernel)
    if e.layout == "me":
        return s[-2] * (s[0] if len(s) == 3 else 1)
    return s[1] * (s[2] if len(s) > 2 else 1)  # linear, conv1d


def conv_std(e: md.Conv) -> float:
    if e.init not in OUTPUT_STD:
        raise ValueError(f"{e.key}: unknown init '{e.init}'")
    fan = max(1.0, float(conv_fan_in(e)))
    return e.scale * OUTPUT_STD[e.init] / math.sqrt(fan * INPUT_MOMENT[e.init])


def expected_mean(e: md.Conv, w: torch.Tensor) -> torch.Tensor:
    """Expected output of each channel of layer e (weights w) for inputs of mean INPUT_MEAN.

    The sum of a channel's weights times the share of them that typically reaches an output
    (fan-in over all inputs: the present taps of a sparse kernel, 1/8 for stride-2 transposes).
    """
    m = INPUT_MEAN.get(e.init, 0.0)
    out_axis = md.OUT_AXIS[e.layout] % w.dim()
    sums = w.sum(dim=[d for d in range(w.dim()) if d != out_axis])
    present = min(1.0, conv_fan_in(e) * w.shape[out_axis] / w.numel())
    return sums * (m * present)


def batch_norm(prefix: str, c: int, seed: int, residual: bool, mean=None) -> dict:
    g = generator(seed, prefix)
    lo, hi = BN_WEIGHT_RESIDUAL if residual else BN_WEIGHT
    return {
        prefix + ".weight": uniform(g, (c,), lo, hi),
        prefix + ".bias": normal(g, (c,), 0.1),
        prefix + ".running_mean": normal(g, (c,), 0.1) + (0.0 if mean is None else mean),
        prefix + ".running_var": uniform(g, (c,), *BN_VAR),
        prefix + ".num_batches_tracked": torch.tensor(1000, dtype=torch.int64),
    }


def param_value(e: md.Param, g) -> torch.Tensor:
    s = e.shape
    if e.init == "ln_weight":
        return uniform(g, s, 0.6, 1.4)
    if e.init == "ln_bias":
        return normal(g, s, 0.1)
    if e.init == "embedding":
        return normal(g, s, 0.5)  # word + position + type: variance 0.75 before the LayerNorm
    if e.init == "scale":
        return uniform(g, s, 0.6, 1.0)
    if e.init == "prior":
        return torch.full(s, PRIOR, dtype=torch.float32)
    if e.init == "bias":
        return normal(g, s, 0.05)
    if e.init == "linear":  # attention projections reading LayerNorm outputs
        return normal(g, s, math.sqrt(1.0 / max(1, s[-1])))
    return normal(g, s, 0.1)


def random_state_dict(kind: str, h: dict, seed: int, log=None, prefixes=None) -> dict:
    """Every official key of `kind` with the widths of the hyper-parameters h, seeded.

    prefixes: only the keys that start with one of these (e.g. ("backbone.",) for the 2D
    backbone alone); the values do not depend on it.
    """
    sd = {}
    entries = md.layout(kind, h)
    if prefixes is not None:
        entries = [e for e in entries if e.key.startswith(tuple(prefixes))]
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
            w = normal(g, e.shape, conv_std(e))
            sd[e.key] = w
            if e.bias:
                shape = e.bias_ckpt_shape()
                sd[e.bias_key] = (torch.full(shape, PRIOR, dtype=torch.float32) if e.bias_init == "prior"
                                  else normal(g, shape, 0.1))
            if e.bn:
                sd.update(batch_norm(e.bn, e.out_channels, seed, e.init == "residual", expected_mean(e, w)))
        else:
            sd[e.key] = param_value(e, g)
    return sd


def variant_of(width: str) -> str:
    if width not in ("full", "tiny"):
        raise ValueError(f"unknown width '{width}' (expected full or tiny)")
    return "official" if width == "full" else "tiny"


def make_checkpoint(kind: str, width: str, seed: int = 0, log=None) -> dict:
    """The mmengine-style checkpoint dict: meta (with the class names) and state_dict."""
    variant = variant_of(width)
    h = md.variant_hyper(kind, variant)
    defn = md.load_definition(kind)
    sd = random_state_dict(kind, h, seed, log)
    classes = defn["class_names"][1:] if kind == "occupancy" else defn["class_names"]
    return {"meta": {"note": "seeded random weights in the official layout, for tests",
                     "kind": kind, "variant": variant, "seed": seed,
                     "dataset_meta": {"classes": classes}},
            "state_dict": sd}


def write_checkpoint(kind: str, width: str, seed: int, out: str, log=None) -> dict:
    """make_checkpoint saved with torch.save to `out` (folders created); returns the dict."""
    ckpt = make_checkpoint(kind, width, seed, log)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    torch.save(ckpt, out)
    return ckpt


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--kind", required=True, choices=md.KINDS)
    ap.add_argument("--width", required=True, choices=("full", "tiny"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    log = lambda s: print(s, file=sys.stderr, flush=True)  # noqa: E731
    log(f"make_random_checkpoint: {args.kind}/{variant_of(args.width)}, seed {args.seed}")
    sd = write_checkpoint(args.kind, args.width, args.seed, args.out, log)["state_dict"]
    n_params = sum(v.numel() for k, v in sd.items() if v.is_floating_point())
    log(f"make_random_checkpoint: wrote {args.out}: {len(sd)} keys, {n_params / 1e6:.2f} M parameters")
    return 0


if __name__ == "__main__":
    sys.exit(main())
