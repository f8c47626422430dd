"""Network definitions shared by the checkpoint tools.

The supported variants live in models/<kind>.json (the single source of truth, also described
in models/FORMAT.md). This module turns a kind and its width/depth hyper-parameters into
  * the official checkpoint layout (every state_dict key with its shape), and
  * the list of tensors a model file holds (official key names, batch-norm folded).
runtime/model/model_spec.cpp mirrors file_tensors(); keep the two in step.
"""

import json
import os
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

KINDS = ("detection", "occupancy", "grounding")
REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS_DIR = os.path.join(REPO_ROOT, "models")

# Hyper-parameters that the converter reads from tensor shapes; the others come from the
# definition (and an override file). Attention head counts and epsilons are not in any shape.
INFERRED_KEYS = {
    "detection": ("image.stem_channels", "image.stage_planes", "image.stage_blocks",
                  "sparse.in_channels", "sparse.stem_channels", "sparse.stage_channels",
                  "sparse.stage_blocks", "head.in_channels", "head.out_channels",
                  "head.num_reg_outs", "num_classes"),
    "occupancy": ("image.stem_channels", "image.stage_planes", "image.stage_blocks",
                  "fpn.out_channels", "sparse.in_channels", "sparse.stem_channels",
                  "sparse.stage_channels", "sparse.stage_blocks", "neck.in_channels",
                  "neck.n_blocks", "neck.out_channels", "num_classes"),
    "grounding": ("image.stem_channels", "image.stage_planes", "image.stage_blocks",
                  "sparse.in_channels", "sparse.stem_channels", "sparse.stage_channels",
                  "sparse.stage_blocks", "neck.in_channels", "neck.out_channels",
                  "neck.num_classes", "text.vocab_size", "text.max_position_embeddings",
                  "text.type_vocab_size", "text.hidden_size", "text.num_layers",
                  "text.intermediate_size", "decoder.num_layers", "decoder.embed_dims",
                  "decoder.ffn_channels", "head.num_reg_outs"),
}
# Variant keys that no shape shows: from the variant (or the grounding config.json / overrides).
NON_INFERRED_VARIANT_KEYS = {
    "detection": (),
    "occupancy": (),
    "grounding": ("text.num_heads", "text.layer_norm_eps", "decoder.num_heads"),
}


def load_definition(kind: str) -> dict:
    if kind not in KINDS:
        raise ValueError(f"unknown model kind '{kind}' (expected one of {', '.join(KINDS)})")
    with open(os.path.join(MODELS_DIR, f"{kind}.json"), "r", encoding="utf-8") as f:
        d = json.load(f)
    if d.get("format") != "embodied-model-definition" or d.get("version") != 1 or d.get("kind") != kind:
        raise ValueError(f"models/{kind}.json is not a version-1 '{kind}' model definition")
    return d


def variant_hyper(kind: str, variant: str) -> dict:
    """All hyper-parameters of a named variant: shared ones plus the variant's widths."""
    d = load_definition(kind)
    if variant not in d["variants"]:
        raise ValueError(f"{kind} has no variant '{variant}' (known: {', '.join(d['variants'])})")
    h = dict(d["hyper"])
    h.update(d["variants"][variant])
    return h


# --------------------------------------------------------------------------------------------
# Layout entries

# Where the output-channel axis of a weight sits, by layout.
OUT_AXIS = {"dense": 0, "dense_t": 1, "me": -1, "linear": 0, "conv1d": 0}


@dataclass
class Conv:
    """A convolution or linear layer, optionally followed by a frozen batch norm.

    key: the weight key (.weight for torch layers, .kernel for MinkowskiEngine).
    layout: dense (O, I, k...), dense_t (I, O, k...: ConvTranspose), me ([K,] I, O),
            linear (O, I), conv1d (O, I, 1).
    bias: the layer has its own bias (ME biases are stored [1, O] in checkpoints).
    bn: prefix of the following batch norm (its .weight/.bias/.running_mean/...), or None.
    used: False for weights the inference path never reads (checked, not stored).
    fan_in, init, bias_init: for random checkpoints only (tools/make_random_checkpoint.py).
    fan_in: inputs that typically reach one output: input channels times the kernel taps that
            are present (None: every tap of a dense kernel; see the TAPS_* constants).
    init: what the layer reads and its role, which sets the weight scale:
            linear  (input centred, second moment ~1: images, LayerNorm outputs),
            block   (a residual block output: rectified, second moment ~1/2),
            fused   (fused image + point features or their sum with upsampled ones, ~1),
            he      (input after a ReLU), elu (input after batch norm + ELU),
            residual (the last conv of a residual branch, input after a ReLU),
            branch  (the output projection of an attention block, input centred),
            center / cls / reg (prediction layers of a head, input after an activation).
    scale: an extra factor on the weight std.
    """
    key: str
    shape: Tuple[int, ...]
    layout: str
    bias: bool = False
    bn: Optional[str] = None
    used: bool = True
    optional: bool = False
    fan_in: Optional[float] = None
    init: str = "he"
    scale: float = 1.0         # extra factor on the weight std
    bias_init: str = "normal"  # normal, prior (the 0.01 classification prior)

    @property
    def out_channels(self) -> int:
        return self.shape[OUT_AXIS[self.layout]]

    @property
    def stem(self) -> str:
        return self.key.rsplit(".", 1)[0]

    @property
    def bias_key(self) -> str:
        return self.stem + ".bias"

    def bias_ckpt_shape(self) -> Tuple[int, ...]:
        return (1, self.out_channels) if self.layout == "me" else (self.out_channels,)


@dataclass
class Param:
    """A parameter stored as it is (possibly flattened): norms, embeddings, scales."""
    key: str
    shape: Tuple[int, ...]
    file_shape: Optional[Tuple[int, ...]] = None  # None: same as shape
    used: bool = True
    optional: bool = False
    init: str = "normal"  # normal, ln_weight, ln_bias, embedding, scale, prior, bias, linear
    alias_of: Optional[str] = None  # must equal that key's tensor; only the original is stored


@dataclass
class Ignored:
    """A key that may be present and is ignored (buffers of other library versions)."""
    key: str


def bn_keys(prefix: str, c: int):
    return [(prefix + ".weight", (c,)), (prefix + ".bias", (c,)), (prefix + ".running_mean", (c,)),
            (prefix + ".running_var", (c,)), (prefix + ".num_batches_tracked", ())]


# --------------------------------------------------------------------------------------------
# Building blocks

# Present taps of a 3x3x3 sparse kernel (of 27), as counted on indoor RGB-D scans (random
# initialisation only): a submanifold conv on a backbone level sees a surface, a stage's
# stride-2 conv a little less; after generative upsampling all 8 children of every kept voxel
# exist, so a conv there sees a nearly full neighbourhood. A 1x1 stride-2 downsample reads one
# input when the output's corner child exists (about half the outputs; the others get 0).
TAPS_SURFACE = 14
TAPS_STRIDED = 10
TAPS_GENERATED = 22


def resnet50_2d(prefix: str, stem: int, planes: List[int], blocks: List[int]) -> list:
    """mmdet ResNet (pytorch style, Bottleneck, expansion 4), every conv followed by BN."""
    out = [Conv(prefix + "conv1.weight", (stem, 3, 7, 7), "dense", bn=prefix + "bn1", init="linear")]
    cin = stem
    for s, (p, nb) in enumerate(zip(planes, blocks), start=1):
        stride = 1 if s == 1 else 2
        for b in range(nb):
            lp = f"{prefix}layer{s}.{b}."
            # conv1 and the shortcut read a block output
            out.append(Conv(lp + "conv1.weight", (p, cin, 1, 1), "dense", bn=lp + "bn1", init="block"))
            out.append(Conv(lp + "conv2.weight", (p, p, 3, 3), "dense", bn=lp + "bn2"))
            out.append(Conv(lp + "conv3.weight", (4 * p, p, 1, 1), "dense", bn=lp + "bn3", init="residual"))
            if b == 0 and (stride != 1 or cin != 4 * p):
                out.append(Conv(lp + "downsample.0.weight", (4 * p, cin, 1, 1), "dense", bn=lp + "downsample.1",
                                init="block"))
            cin = 4 * p
    return out


def mink_resnet34(prefix: str, cin: int, stem: int, chans: List[int], blocks: List[int]) -> list:
    """EmbodiedScan MinkResNet (BasicBlock), conv1 + instance norm + max pool, stride-2 stages."""
    out = [Conv(prefix + "conv1.kernel", (27, cin, stem), "me", init="linear"),  # instance-normed
           Param(prefix + "norm1.weight", (1, stem), (stem,), init="ln_weight"),
           Param(prefix + "norm1.bias", (1, stem), (stem,), init="ln_bias")]
    c = stem
    for s, (p, nb) in enumerate(zip(chans, blocks), start=1):
        for b in range(nb):
            lp = f"{prefix}layer{s}.{b}."
            # conv1 and the shortcut read a block output. Every stage starts with a stride-2
            # block whose 1x1 stride-2 shortcut reaches only about half of its rows: its branch
            # is not scaled down like the others but carries half the variance.
            taps = TAPS_STRIDED if b == 0 else TAPS_SURFACE
            out.append(Conv(lp + "conv1.kernel", (27, c, p), "me", bn=lp + "norm1.bn", fan_in=c * taps,
                            init="block"))
            out.append(Conv(lp + "conv2.kernel", (27, p, p), "me", bn=lp + "norm2.bn", fan_in=p * TAPS_SURFACE,
                            init="he" if b == 0 else "residual", scale=0.5 ** 0.5 if b == 0 else 1.0))
            if b == 0:
                out.append(Conv(lp + "downsample.0.kernel", (1, c, p), "me", bn=lp + "downsample.1.bn", fan_in=c,
                                init="block"))
            c = p
    return out


def mink_top_down(prefix: str, in_chans: List[int], out_c: int) -> list:
    """FCAF3D-style top-down blocks (detection head, grounding neck), ELU after every BN.

    out_block_i and up_block_i.0 read the level's (fused or united) features, up_block_i.3 an
    ELU output; the generative transpose gives every child its one parent.
    """
    out = []
    for i, c in enumerate(in_chans):
        if i > 0:
            cp = in_chans[i - 1]
            out.append(Conv(f"{prefix}up_block_{i}.0.kernel", (8, c, cp), "me", bn=f"{prefix}up_block_{i}.1.bn",
                            fan_in=c, init="fused"))
            out.append(Conv(f"{prefix}up_block_{i}.3.kernel", (27, cp, cp), "me", bn=f"{prefix}up_block_{i}.4.bn",
                            fan_in=cp * TAPS_GENERATED, init="elu"))
        out.append(Conv(f"{prefix}out_block_{i}.0.kernel", (27, c, out_c), "me", bn=f"{prefix}out_block_{i}.1.bn",
                        fan_in=c * TAPS_GENERATED, init="fused"))
    return out


# --------------------------------------------------------------------------------------------
# Per-kind layouts


def _stage_out(h: dict) -> List[int]:
    return [4 * p for p in h["image.stage_planes"]]


def detection_layout(h: dict) -> list:
    out = resnet50_2d("backbone.", h["image.stem_channels"], h["image.stage_planes"], h["image.stage_blocks"])
    out += mink_resnet34("backbone_3d.", h["sparse.in_channels"], h["sparse.stem_channels"],
                         h["sparse.stage_channels"], h["sparse.stage_blocks"])
    hin, hout = h["head.in_channels"], h["head.out_channels"]
    out += mink_top_down("bbox_head.", hin, hout)
    out.append(Conv("bbox_head.conv_center.kernel", (hout, 1), "me", init="center"))
    out.append(Conv("bbox_head.conv_reg.kernel", (hout, h["head.num_reg_outs"]), "me", init="reg"))
    out.append(Conv("bbox_head.conv_cls.kernel", (hout, h["num_classes"]), "me", bias=True, init="cls",
                    bias_init="prior"))
    for i in range(len(hin)):
        out.append(Param(f"bbox_head.scales.{i}.scale", (), init="scale"))
    return out


def occupancy_layout(h: dict) -> list:
    out = resnet50_2d("backbone.", h["image.stem_channels"], h["image.stage_planes"], h["image.stage_blocks"])
    f, levels = h["fpn.out_channels"], len(_stage_out(h))
    for i, c in enumerate(_stage_out(h)):
        # P2 sums the four laterals (top-down pathway): each gets a quarter of the variance
        out.append(Conv(f"neck.lateral_convs.{i}.conv.weight", (f, c, 1, 1), "dense", bias=True, init="he",
                        fan_in=c * levels))
    for i in range(len(_stage_out(h))):
        out.append(Conv(f"neck.fpn_convs.{i}.conv.weight", (f, f, 3, 3), "dense", bias=True, init="linear",
                        used=(i == 0)))
    out += mink_resnet34("backbone_3d.", h["sparse.in_channels"], h["sparse.stem_channels"],
                         h["sparse.stage_channels"], h["sparse.stage_blocks"])
    c0, nblocks, oc = h["neck.in_channels"], h["neck.n_blocks"], h["neck.out_channels"]
    chans = [c0 * 2 ** i for i in range(len(nblocks))]
    for i, nb in enumerate(nblocks):
        c = chans[i]
        for b in range(nb):
            lp = f"neck_3d.down_layer_{i}.{b}."
            cin = chans[i - 1] if (i > 0 and b == 0) else c
            out.append(Conv(lp + "conv1.weight", (c, cin, 3, 3, 3), "dense", bn=lp + "norm1", init="fused"
                            if i == 0 else "he"))  # the first reads the fused volume
            out.append(Conv(lp + "conv2.weight", (c, c, 3, 3, 3), "dense", bn=lp + "norm2", init="residual"))
            if i > 0 and b == 0:
                out.append(Conv(lp + "downsample.0.weight", (c, cin, 1, 1, 1), "dense", bn=lp + "downsample.1"))
        if i > 0:
            cp = chans[i - 1]
            out.append(Conv(f"neck_3d.up_block_{i}.0.weight", (c, cp, 2, 2, 2), "dense_t", bn=f"neck_3d.up_block_{i}.1",
                            fan_in=c))
            out.append(Conv(f"neck_3d.up_block_{i}.3.weight", (cp, cp, 3, 3, 3), "dense", bn=f"neck_3d.up_block_{i}.4"))
        out.append(Conv(f"neck_3d.out_block_{i}.0.weight", (oc, c, 3, 3, 3), "dense", bn=f"neck_3d.out_block_{i}.1",
                        used=(i == 0)))
    for i in range(len(nblocks)):
        out.append(Conv(f"bbox_head.occ.{i}.weight", (h["num_classes"], oc, 1, 1, 1), "dense", init="he",
                        used=(i == 0)))
    return out


def _posembed(prefix: str, cin: int, d: int, used: bool = True) -> list:
    return [Conv(prefix + "position_embedding_head.0.weight", (d, cin, 1), "conv1d", bias=True,
                 bn=prefix + "position_embedding_head.1", used=used, init="linear"),  # reads boxes / xyz
            Conv(prefix + "position_embedding_head.3.weight", (d, d, 1), "conv1d", bias=True, used=used)]


def grounding_layout(h: dict) -> list:
    out = resnet50_2d("backbone.", h["image.stem_channels"], h["image.stage_planes"], h["image.stage_blocks"])
    out += mink_resnet34("backbone_3d.", h["sparse.in_channels"], h["sparse.stem_channels"],
                         h["sparse.stage_channels"], h["sparse.stage_blocks"])
    nin, nout = h["neck.in_channels"], h["neck.out_channels"]
    out += mink_top_down("neck_3d.", nin, nout)
    out.append(Conv("neck_3d.conv_cls.kernel", (nout, h["neck.num_classes"]), "me", bias=True, init="cls",
                    bias_init="prior"))
    # RoBERTa (transformers RobertaModel)
    H, I, V = h["text.hidden_size"], h["text.intermediate_size"], h["text.vocab_size"]
    t = "text_encoder."
    out += [Param(t + "embeddings.word_embeddings.weight", (V, H), init="embedding"),
            Param(t + "embeddings.position_embeddings.weight", (h["text.max_position_embeddings"], H), init="embedding"),
            Param(t + "embeddings.token_type_embeddings.weight", (h["text.type_vocab_size"], H), init="embedding"),
            Param(t + "embeddings.LayerNorm.weight", (H,), init="ln_weight"),
            Param(t + "embeddings.LayerNorm.bias", (H,), init="ln_bias"),
            Ignored(t + "embeddings.position_ids"), Ignored(t + "embeddings.token_type_ids")]
    for i in range(h["text.num_layers"]):
        lp = f"{t}encoder.layer.{i}."
        for n in ("query", "key", "value"):
            out.append(Conv(lp + f"attention.self.{n}.weight", (H, H), "linear", bias=True, init="linear"))
        out.append(Conv(lp + "attention.output.dense.weight", (H, H), "linear", bias=True, init="branch"))
        out += [Param(lp + "attention.output.LayerNorm.weight", (H,), init="ln_weight"),
                Param(lp + "attention.output.LayerNorm.bias", (H,), init="ln_bias")]
        out.append(Conv(lp + "intermediate.dense.weight", (I, H), "linear", bias=True, init="linear"))
        out.append(Conv(lp + "output.dense.weight", (H, I), "linear", bias=True, init="residual"))  # reads GELU
        out += [Param(lp + "output.LayerNorm.weight", (H,), init="ln_weight"),
                Param(lp + "output.LayerNorm.bias", (H,), init="ln_bias")]
    out.append(Conv(t + "pooler.dense.weight", (H, H), "linear", bias=True, init="linear", used=False, optional=True))
    D, F = h["decoder.embed_dims"], h["decoder.ffn_channels"]
    out.append(Conv("text_feat_map.weight", (D, H), "linear", bias=True, init="linear"))
    for i in range(h["decoder.num_layers"]):
        lp = f"decoder.layers.{i}."
        for a in ("self_attn", "cross_attn_text", "cross_attn"):
            out += [Param(lp + f"{a}.attn.in_proj_weight", (3 * D, D), init="linear"),
                    Param(lp + f"{a}.attn.in_proj_bias", (3 * D,), init="bias")]
            out.append(Conv(lp + f"{a}.attn.out_proj.weight", (D, D), "linear", bias=True, init="branch"))
        out.append(Conv(lp + "ffn.layers.0.0.weight", (F, D), "linear", bias=True, init="linear"))
        out.append(Conv(lp + "ffn.layers.1.weight", (D, F), "linear", bias=True, init="residual"))  # reads ReLU
        for n in range(4):
            out += [Param(lp + f"norms.{n}.weight", (D,), init="ln_weight"),
                    Param(lp + f"norms.{n}.bias", (D,), init="ln_bias")]
        out += _posembed(lp + "self_posembed.", 3, D, used=False)
    out += _posembed("decoder.self_posembed.", 9, D)
    out += _posembed("decoder.cross_posembed.", 3, D)
    out += [Param("decoder.norm.weight", (D,), init="ln_weight"), Param("decoder.norm.bias", (D,), init="ln_bias")]
    # One shared prediction head stored num_pred_layers times; index 0 is kept.
    R = h["head.num_reg_outs"]
    for j in range(h["head.num_pred_layers"]):
        alias = None if j == 0 else "bbox_head.cls_branches.0.bias"
        out.append(Param(f"bbox_head.cls_branches.{j}.bias", (1,), init="prior", alias_of=alias))
    for j in range(h["head.num_pred_layers"]):
        for n, shp, init in ((0, (D, D), "linear"), (2, (D, D), "he"), (4, (R, D), "reg")):
            wk, bk = f"bbox_head.reg_branches.{j}.{n}.weight", f"bbox_head.reg_branches.{j}.{n}.bias"
            if j == 0:
                out.append(Conv(wk, shp, "linear", bias=True, init=init))
            else:
                out.append(Param(wk, shp, alias_of=f"bbox_head.reg_branches.0.{n}.weight"))
                out.append(Param(bk, (shp[0],), alias_of=f"bbox_head.reg_branches.0.{n}.bias"))
    return out


LAYOUTS = {"detection": detection_layout, "occupancy": occupancy_layout, "grounding": grounding_layout}


def layout(kind: str, h: dict) -> list:
    return LAYOUTS[kind](h)


def checkpoint_keys(entries: list) -> Dict[str, dict]:
    """Official state_dict keys -> {shape, optional, dtype}; Ignored keys are not listed."""
    keys: Dict[str, dict] = {}

    def add(k, shape, optional=False, dtype="float"):
        keys[k] = {"shape": tuple(shape), "optional": optional, "dtype": dtype}

    for e in entries:
        if isinstance(e, Conv):
            add(e.key, e.shape, e.optional)
            if e.bias:
                add(e.bias_key, e.bias_ckpt_shape(), e.optional)
            if e.bn:
                for k, s in bn_keys(e.bn, e.out_channels):
                    if k.endswith("num_batches_tracked"):
                        add(k, s, True, "int")
                    else:
                        add(k, s, e.optional)
        elif isinstance(e, Param):
            add(e.key, e.shape, e.optional)
    return keys


def ignored_keys(entries: list) -> List[str]:
    return [e.key for e in entries if isinstance(e, Ignored)]


def file_tensors(entries: list) -> List[Tuple[str, Tuple[int, ...]]]:
    """(name, shape) of every tensor a model file stores, in file order."""
    out = []
    for e in entries:
        if isinstance(e, Conv) and e.used:
            out.append((e.key, tuple(e.shape)))
            if e.bias or e.bn:
                out.append((e.bias_key, (e.out_channels,)))
        elif isinstance(e, Param) and e.used and e.alias_of is None:
            out.append((e.key, tuple(e.file_shape if e.file_shape is not None else e.shape)))
    return out
