#!/usr/bin/env python3
"""Converts an official EmbodiedScan checkpoint (.pth) into a model file (models/FORMAT.md).

  python3 tools/convert_checkpoint.py --kind detection|occupancy|grounding \
      --checkpoint IN.pth --out OUT [--dtype fp32|fp16] [--overrides FILE] [--vocab DIR]

* Reads the weights under 'state_dict' (other top-level entries such as meta or optimizer state
  are ignored), checks every key and shape against the official layout, and refuses with the
  lists of missing, unexpected and mis-shaped keys.
* Channel widths, depths and class counts come from the tensor shapes, so a reduced-width
  checkpoint in the official layout converts unchanged; the other hyper-parameters come from
  models/<kind>.json, optionally overridden by a small JSON file (models/README.md).
* Folds every frozen batch norm into the convolution before it (models/FORMAT.md lists the rules).
* Grounding needs --vocab DIR: a RoBERTa folder with vocab.json and merges.txt (and optionally
  config.json, whose sizes are checked against the checkpoint); they are carried in the file.
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import model_defs as md  # noqa: E402
import model_file as mf  # noqa: E402


class ConversionError(Exception):
    pass


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


# --------------------------------------------------------------------------------------------
# Loading


def load_state_dict(path: str) -> dict:
    if not os.path.isfile(path):
        raise ConversionError(f"checkpoint '{path}' does not exist")
    size = os.path.getsize(path)
    log(f"convert: loading {path} ({size / 1e6:.1f} MB)")
    t0 = time.time()
    try:
        obj = torch.load(path, map_location="cpu")
    except Exception as e:  # torch raises many kinds of errors on a bad file
        raise ConversionError(f"cannot read checkpoint '{path}': {e}") from e
    log(f"convert: loaded in {time.time() - t0:.1f} s")
    if isinstance(obj, dict) and "state_dict" in obj:
        sd = obj["state_dict"]
    elif isinstance(obj, dict) and obj and all(isinstance(v, torch.Tensor) for v in obj.values()):
        log("convert: no 'state_dict' entry; reading the file as a bare state_dict")
        sd = obj
    else:
        raise ConversionError(f"'{path}' has no 'state_dict' entry (top-level keys: "
                              f"{', '.join(map(str, obj.keys())) if isinstance(obj, dict) else type(obj).__name__})")
    if not isinstance(sd, dict):
        raise ConversionError("'state_dict' is not a dict of tensors")
    return {k: v for k, v in sd.items()}


# --------------------------------------------------------------------------------------------
# Inference of widths and depths from shapes


def _shape(sd, key, dim):
    if key not in sd:
        raise KeyError(key)
    return int(sd[key].shape[dim])


def _count(sd, fmt: str, start: int = 0) -> int:
    n = start
    while fmt.format(n) in sd:
        n += 1
    return n - start


def infer_widths(kind: str, sd: dict) -> dict:
    h = {}
    nst = _count(sd, "backbone.layer{}.0.conv1.weight", 1)
    h["image.stem_channels"] = _shape(sd, "backbone.conv1.weight", 0)
    h["image.stage_planes"] = [_shape(sd, f"backbone.layer{s}.0.conv1.weight", 0) for s in range(1, nst + 1)]
    h["image.stage_blocks"] = [_count(sd, f"backbone.layer{s}.{{}}.conv1.weight") for s in range(1, nst + 1)]
    nsp = _count(sd, "backbone_3d.layer{}.0.conv1.kernel", 1)
    h["sparse.in_channels"] = _shape(sd, "backbone_3d.conv1.kernel", 1)
    h["sparse.stem_channels"] = _shape(sd, "backbone_3d.conv1.kernel", 2)
    h["sparse.stage_channels"] = [_shape(sd, f"backbone_3d.layer{s}.0.conv1.kernel", 2) for s in range(1, nsp + 1)]
    h["sparse.stage_blocks"] = [_count(sd, f"backbone_3d.layer{s}.{{}}.conv1.kernel") for s in range(1, nsp + 1)]
    if kind == "detection":
        nl = _count(sd, "bbox_head.out_block_{}.0.kernel")
        h["head.in_channels"] = [_shape(sd, f"bbox_head.out_block_{i}.0.kernel", 1) for i in range(nl)]
        h["head.out_channels"] = _shape(sd, "bbox_head.out_block_0.0.kernel", 2)
        h["head.num_reg_outs"] = _shape(sd, "bbox_head.conv_reg.kernel", 1)
        h["num_classes"] = _shape(sd, "bbox_head.conv_cls.kernel", 1)
    elif kind == "occupancy":
        h["fpn.out_channels"] = _shape(sd, "neck.lateral_convs.0.conv.weight", 0)
        h["neck.in_channels"] = _shape(sd, "neck_3d.down_layer_0.0.conv1.weight", 1)
        nl = _count(sd, "neck_3d.down_layer_{}.0.conv1.weight")
        h["neck.n_blocks"] = [_count(sd, f"neck_3d.down_layer_{i}.{{}}.conv1.weight") for i in range(nl)]
        h["neck.out_channels"] = _shape(sd, "neck_3d.out_block_0.0.weight", 0)
        h["num_classes"] = _shape(sd, "bbox_head.occ.0.weight", 0)
    else:
        nl = _count(sd, "neck_3d.out_block_{}.0.kernel")
        h["neck.in_channels"] = [_shape(sd, f"neck_3d.out_block_{i}.0.kernel", 1) for i in range(nl)]
        h["neck.out_channels"] = _shape(sd, "neck_3d.out_block_0.0.kernel", 2)
        h["neck.num_classes"] = _shape(sd, "neck_3d.conv_cls.kernel", 1)
        t = "text_encoder."
        h["text.vocab_size"] = _shape(sd, t + "embeddings.word_embeddings.weight", 0)
        h["text.hidden_size"] = _shape(sd, t + "embeddings.word_embeddings.weight", 1)
        h["text.max_position_embeddings"] = _shape(sd, t + "embeddings.position_embeddings.weight", 0)
        h["text.type_vocab_size"] = _shape(sd, t + "embeddings.token_type_embeddings.weight", 0)
        h["text.num_layers"] = _count(sd, t + "encoder.layer.{}.attention.self.query.weight")
        h["text.intermediate_size"] = _shape(sd, t + "encoder.layer.0.intermediate.dense.weight", 0)
        h["decoder.num_layers"] = _count(sd, "decoder.layers.{}.self_attn.attn.in_proj_weight")
        h["decoder.embed_dims"] = _shape(sd, "decoder.norm.weight", 0)
        h["decoder.ffn_channels"] = _shape(sd, "decoder.layers.0.ffn.layers.0.0.weight", 0)
        h["head.num_reg_outs"] = _shape(sd, "bbox_head.reg_branches.0.4.weight", 0)
    return h


def check_consistency(kind: str, h: dict) -> list:
    """Relations between widths that the fusion imposes; returns messages."""
    errs = []
    planes, sparse = h["image.stage_planes"], h["sparse.stage_channels"]
    if kind in ("detection", "grounding"):
        key = "head.in_channels" if kind == "detection" else "neck.in_channels"
        fused = [s + 4 * p for s, p in zip(sparse, planes)]
        if len(planes) != len(sparse) or h[key] != fused:
            errs.append(f"{key} {h[key]} must equal sparse.stage_channels + 4 * image.stage_planes = {fused} "
                        "(fused features are [sparse, image])")
    else:
        want = h["fpn.out_channels"] + sparse[-1]
        if h["neck.in_channels"] != want:
            errs.append(f"neck.in_channels {h['neck.in_channels']} must equal fpn.out_channels + the last sparse "
                        f"width = {want} (the volume is [image, points])")
    if kind == "grounding":
        for hk, dk in (("text.num_heads", "text.hidden_size"), ("decoder.num_heads", "decoder.embed_dims")):
            if h[hk] <= 0 or h[dk] % h[hk] != 0:
                errs.append(f"{hk} {h[hk]} must divide {dk} {h[dk]}")
    return errs


# --------------------------------------------------------------------------------------------
# Hyper-parameters: definition, variant, config.json, overrides


def read_overrides(path: str, kind: str, defn: dict) -> dict:
    try:
        with open(path, "r", encoding="utf-8") as f:
            ov = json.load(f)
    except (OSError, ValueError) as e:
        raise ConversionError(f"cannot read overrides '{path}': {e}") from e
    if not isinstance(ov, dict):
        raise ConversionError(f"overrides '{path}' must be a JSON object of hyper-parameter: value")
    known = dict(defn["hyper"])
    for k in md.NON_INFERRED_VARIANT_KEYS[kind]:
        known[k] = defn["variants"]["official"][k]
    out = {}
    for k, v in ov.items():
        if k == "comment":
            continue
        if k in md.INFERRED_KEYS[kind]:
            raise ConversionError(f"overrides '{path}': '{k}' is read from the checkpoint's tensor shapes "
                                  "and cannot be overridden")
        if k not in known:
            raise ConversionError(f"overrides '{path}': unknown hyper-parameter '{k}' for {kind} "
                                  f"(known: {', '.join(sorted(known))})")
        ref = known[k]
        ok = (type(v) is type(ref)) or (isinstance(ref, float) and type(v) is int)
        if isinstance(ref, list):
            ok = isinstance(v, list) and len(v) > 0 and all(
                (type(x) is type(ref[0])) or (isinstance(ref[0], float) and type(x) is int) for x in v)
        if not ok:
            raise ConversionError(f"overrides '{path}': '{k}' must be {type(ref).__name__} like {ref!r}, got {v!r}")
        out[k] = float(v) if isinstance(ref, float) else ([float(x) for x in v] if isinstance(ref, list) and
                                                          isinstance(ref[0], float) else v)
    return out


def read_vocab(vocab_dir: str, h: dict) -> dict:
    if not vocab_dir:
        raise ConversionError("grounding needs --vocab DIR: a RoBERTa tokenizer folder with vocab.json and "
                              "merges.txt (optionally config.json); the robot reads them from the model file")
    blobs = {}
    for name in ("vocab.json", "merges.txt"):
        p = os.path.join(vocab_dir, name)
        if not os.path.isfile(p):
            raise ConversionError(f"--vocab {vocab_dir}: '{name}' is missing")
        with open(p, "rb") as f:
            blobs[name] = f.read()
    try:
        vocab = json.loads(blobs["vocab.json"].decode("utf-8"))
    except ValueError as e:
        raise ConversionError(f"--vocab {vocab_dir}: vocab.json is not valid JSON: {e}") from e
    if not isinstance(vocab, dict) or len(vocab) != h["text.vocab_size"]:
        raise ConversionError(f"--vocab {vocab_dir}: vocab.json has {len(vocab) if isinstance(vocab, dict) else '?'} "
                              f"entries, the checkpoint's word embeddings have {h['text.vocab_size']}")
    if not blobs["merges.txt"].strip():
        raise ConversionError(f"--vocab {vocab_dir}: merges.txt is empty")
    cfg_path = os.path.join(vocab_dir, "config.json")
    if os.path.isfile(cfg_path):
        with open(cfg_path, "rb") as f:
            blobs["config.json"] = f.read()
    return blobs


CONFIG_JSON_KEYS = {"hidden_size": "text.hidden_size", "num_hidden_layers": "text.num_layers",
                    "intermediate_size": "text.intermediate_size", "vocab_size": "text.vocab_size",
                    "max_position_embeddings": "text.max_position_embeddings",
                    "type_vocab_size": "text.type_vocab_size"}


def apply_text_config(blobs: dict, h: dict) -> None:
    """Takes heads and eps from config.json and checks its sizes against the checkpoint."""
    if "config.json" not in blobs:
        return
    try:
        cfg = json.loads(blobs["config.json"].decode("utf-8"))
    except ValueError as e:
        raise ConversionError(f"config.json is not valid JSON: {e}") from e
    errs = []
    for ck, hk in CONFIG_JSON_KEYS.items():
        if ck in cfg and cfg[ck] != h[hk]:
            errs.append(f"config.json {ck} = {cfg[ck]} but the checkpoint has {hk} = {h[hk]}")
    if cfg.get("hidden_act", "gelu") != "gelu":
        errs.append(f"config.json hidden_act '{cfg['hidden_act']}' is not supported (only exact gelu)")
    if errs:
        raise ConversionError("text encoder config does not match the checkpoint:\n  " + "\n  ".join(errs))
    if "num_attention_heads" in cfg:
        h["text.num_heads"] = int(cfg["num_attention_heads"])
    if "layer_norm_eps" in cfg:
        h["text.layer_norm_eps"] = float(cfg["layer_norm_eps"])


def match_variant(kind: str, defn: dict, h: dict) -> str:
    for name, v in defn["variants"].items():
        if all(h.get(k) == v[k] for k in md.INFERRED_KEYS[kind] + md.NON_INFERRED_VARIANT_KEYS[kind]):
            return name
    return "custom"


def build_hyper(kind: str, defn: dict, inferred: dict, overrides: dict, blobs: dict) -> dict:
    h = dict(defn["hyper"])
    h.update(inferred)
    official = defn["variants"]["official"]
    for k in md.NON_INFERRED_VARIANT_KEYS[kind]:
        # The variant whose widths match gives the heads; otherwise the official values.
        h[k] = official[k]
        for v in defn["variants"].values():
            if all(inferred.get(ik) == v[ik] for ik in md.INFERRED_KEYS[kind]):
                h[k] = v[k]
                break
    if kind == "grounding":
        apply_text_config(blobs, h)
    h.update(overrides)
    return h


# --------------------------------------------------------------------------------------------
# Checking the keys


def _limited(items, n=25):
    items = list(items)
    s = "\n    ".join(items[:n])
    return s + (f"\n    ... and {len(items) - n} more" if len(items) > n else "")


def check_keys(kind: str, sd: dict, entries: list, variant_hint: str) -> None:
    expected = md.checkpoint_keys(entries)
    ignored = set(md.ignored_keys(entries))
    missing = [k for k, e in expected.items() if k not in sd and not e["optional"]]
    unexpected = [k for k in sd if k not in expected and k not in ignored]
    misshaped = []
    for k, e in expected.items():
        if k in sd:
            t = sd[k]
            if not isinstance(t, torch.Tensor):
                misshaped.append(f"{k}: not a tensor ({type(t).__name__})")
            elif tuple(t.shape) != e["shape"]:
                misshaped.append(f"{k}: checkpoint {list(t.shape)}, expected {list(e['shape'])}")
            elif e["dtype"] == "float" and not t.is_floating_point():
                misshaped.append(f"{k}: dtype {t.dtype}, expected a floating-point tensor")
    if missing or unexpected or misshaped:
        parts = [f"the checkpoint does not match the {kind} network ({variant_hint}):"]
        if missing:
            parts.append(f"  missing keys ({len(missing)}):\n    " + _limited(missing))
        if unexpected:
            parts.append(f"  unexpected keys ({len(unexpected)}):\n    " + _limited(unexpected))
        if misshaped:
            parts.append(f"  mis-shaped keys ({len(misshaped)}):\n    " + _limited(misshaped))
        prefixes = sorted({k.split(".")[0] for k in sd})
        parts.append(f"  (checkpoint prefixes: {', '.join(prefixes)}; is --kind {kind} right?)")
        raise ConversionError("\n".join(parts))
    for e in entries:
        if isinstance(e, md.Param) and e.alias_of is not None and e.key in sd:
            if not torch.equal(sd[e.key], sd[e.alias_of]):
                raise ConversionError(f"{e.key} differs from {e.alias_of}; the head is shared in the official "
                                      "network (share_pred_layer=True), so they must be equal")


# --------------------------------------------------------------------------------------------
# Folding


def fold_conv(e: md.Conv, sd: dict, eps: float):
    """Returns (weight, bias or None) as float32 arrays, the batch norm folded in (in float64)."""
    w = sd[e.key].detach().to(torch.float64)
    b = None
    if e.bias:
        b = sd[e.bias_key].detach().to(torch.float64).reshape(-1)
    if e.bn:
        g, beta, mean, var = (sd[e.bn + n].detach().to(torch.float64)
                              for n in (".weight", ".bias", ".running_mean", ".running_var"))
        s = g / torch.sqrt(var + eps)
        shape = [1] * w.dim()
        shape[md.OUT_AXIS[e.layout] % w.dim()] = -1
        copied = w.data_ptr() != sd[e.key].data_ptr()  # .to() made a copy: scale it in place
        w = w.mul_(s.reshape(shape)) if copied else w * s.reshape(shape)
        b = beta + ((b if b is not None else 0.0) - mean) * s
    return w.to(torch.float32).numpy(), (None if b is None else b.to(torch.float32).numpy())


def file_tensor_producers(entries: list, sd: dict, eps: float):
    """(name, shape, produce) in file order, mirroring md.file_tensors(); produce() computes the
    float32 values when the writer reaches the tensor, so a 3 GB model is folded one layer at a
    time."""
    out = []
    for e in entries:
        if isinstance(e, md.Conv) and e.used:
            cache = {}

            def weight(e=e, cache=cache):
                cache["wb"] = fold_conv(e, sd, eps)
                return cache["wb"][0]

            def bias(cache=cache):
                return cache.pop("wb")[1]  # the weight, written just before, computed it

            out.append((e.key, tuple(e.shape), weight))
            if e.bias or e.bn:
                out.append((e.bias_key, (e.out_channels,), bias))
        elif isinstance(e, md.Param) and e.used and e.alias_of is None:
            shape = tuple(e.file_shape if e.file_shape is not None else e.shape)

            def param(e=e, shape=shape):
                return sd[e.key].detach().to(torch.float32).numpy().reshape(shape)

            out.append((e.key, shape, param))
    return out


def checked(name, produce, dtype, dump_dir):
    """Wraps a producer with the value checks (and the test dump)."""
    def run():
        a = produce()
        if not np.all(np.isfinite(a)):
            raise ConversionError(f"tensor {name} has NaN or Inf values after folding")
        if dtype == "fp16" and a.size and np.abs(a).max() > 65504.0:
            raise ConversionError(f"tensor {name} has values beyond the fp16 range; convert with --dtype fp32")
        if dump_dir:
            np.save(os.path.join(dump_dir, name + ".npy"), a)
        return a
    return run


# --------------------------------------------------------------------------------------------


def convert(kind: str, sd: dict, out: str, dtype: str = "fp32", overrides_path: str = None,
            vocab_dir: str = None, dump_dir: str = None) -> dict:
    defn = md.load_definition(kind)
    try:
        inferred = infer_widths(kind, sd)
    except KeyError as e:
        # The layout is too far off to read widths; compare with the official layout instead.
        official = md.layout(kind, md.variant_hyper(kind, "official"))
        try:
            check_keys(kind, sd, official, "compared with the official widths")
        except ConversionError as ce:
            raise ConversionError(f"cannot read the widths (key {e} is missing)\n{ce}") from None
        raise ConversionError(f"cannot read the widths: key {e} is missing") from None
    overrides = read_overrides(overrides_path, kind, defn) if overrides_path else {}
    blobs = read_vocab(vocab_dir, inferred) if kind == "grounding" else {}
    h = build_hyper(kind, defn, inferred, overrides, blobs)
    entries = md.layout(kind, h)
    check_keys(kind, sd, entries, "widths read from its shapes: " +
               ", ".join(f"{k}={inferred[k]}" for k in md.INFERRED_KEYS[kind]))
    errs = check_consistency(kind, h)
    if errs:
        raise ConversionError("inconsistent widths:\n  " + "\n  ".join(errs))
    variant = match_variant(kind, defn, h)
    log(f"convert: {kind}, variant '{variant}', {len(sd)} checkpoint keys")
    tensors = file_tensor_producers(entries, sd, float(h["bn.eps"]))
    assert [(n, s) for n, s, _ in tensors] == md.file_tensors(entries)
    classes = list(defn["class_names"])
    if kind != "grounding" and len(classes) != h["num_classes"]:
        raise ConversionError(f"the checkpoint has {h['num_classes']} classes, models/{kind}.json names "
                              f"{len(classes)}; a different class set needs its own definition")
    if dump_dir:
        os.makedirs(dump_dir, exist_ok=True)
    tensors = [(n, s, checked(n, p, dtype, dump_dir)) for n, s, p in tensors]
    total = sum(math.prod(s) for _, s, _ in tensors)
    log(f"convert: writing {out}: {len(tensors)} tensors, {total / 1e6:.2f} M values as {dtype}")
    try:
        summary = mf.write_model_file(out, kind, variant, h, classes, blobs, tensors, dtype, log=log)
    except ConversionError:
        if os.path.exists(out):
            os.remove(out)  # never leave a partial file behind
        raise
    log(f"convert: done, {summary['file_bytes'] / 1e6:.1f} MB, crc32 {summary['crc32']:08x}")
    summary.update({"variant": variant, "hyper": h})
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Convert an official EmbodiedScan checkpoint into a model file.")
    ap.add_argument("--kind", required=True, choices=md.KINDS)
    ap.add_argument("--checkpoint", required=True, help="official .pth (mmengine dict with 'state_dict')")
    ap.add_argument("--out", required=True, help="model file to write")
    ap.add_argument("--dtype", default="fp32", choices=("fp32", "fp16"), help="storage type of the weights")
    ap.add_argument("--overrides", help="JSON object of hyper-parameters to change (models/README.md)")
    ap.add_argument("--vocab", help="grounding: RoBERTa folder with vocab.json, merges.txt[, config.json]")
    ap.add_argument("--dump-tensors", help=argparse.SUPPRESS)  # tests: one .npy per file tensor
    args = ap.parse_args(argv)
    try:
        if args.kind == "grounding" and not args.vocab:
            read_vocab(None, {})
        sd = load_state_dict(args.checkpoint)
        convert(args.kind, sd, args.out, args.dtype, args.overrides, args.vocab, args.dump_tensors)
    except ConversionError as e:
        print(f"convert_checkpoint: error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
