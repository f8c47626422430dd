"""The EmbodiedScan grounding network (SparseFeatureFusion3DGrounder) at inference.

Scene part (prompt-independent): ResNet50 (base 16) maps of every view, MinkResNet34 on the
1 cm voxels, per-level fusion (detector.encode_scene), then the MinkNeck: the FCAF3D top-down
pass (head.top_down) with prefix neck_3d, ELU blocks, a 1-class conv_cls logit as the prune
score and 1000 rows per level; its out_block features and voxel min corners are the visual
tokens, levels listed coarsest first (3, 2, 1, 0).

Prompt part: RoBERTa (roberta.py) -> text_feat_map; query selection (the top 256 tokens by the
max over text positions of the contrastive logit on the raw neck features); 6 post-norm decoder
layers (self-attention, text cross-attention, visual cross-attention, FFN; query position =
MLP of the layer's input box, key position = MLP of the token xyz); one shared regression
branch and contrastive embedding for all 7 stages. Each stage's box is decoded from the fixed
seed coordinate (centre = seed + d[0:3], size = clamp(exp(d[3:6]), 0.02), Euler = d[6:9]); the
answer's scores come from the last layer: max over text positions of sigmoid(contrastive(
LayerNorm(query), text)).
"""
import math
import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional

import numpy as np
import torch
import torch.nn.functional as F

from . import sparse_ops as ops
from .checkpoint import Params
from .detector import encode_scene, image_features
from .dump import Dumper
from .gemm import gemm
from .head import top_down
from .roberta import roberta_forward

NECK_PREFIX = "neck_3d"
MAX_TEXT_LEN = 256          # ContrastiveEmbed.max_text_len
MIN_SIZE = 0.02


@dataclass
class GrounderConfig:
    voxel_size: float = 0.01
    prune_budget: int = 1000        # neck pts_prune_threshold
    num_queries: int = 256
    text_heads: int = 12
    text_eps: float = 1e-5
    decoder_heads: int = 8
    top_k: int = 10                 # boxes reported per prompt (the best one and the next ones)
    mode: str = "multiview"


@dataclass
class PromptResult:
    prompt: str
    tokens: List[int]
    truncated: bool
    boxes: np.ndarray = None        # [Q, 9] last layer, in query order
    scores: np.ndarray = None       # [Q]
    order: np.ndarray = None        # query indices by descending score (ties: lower index)
    error: Optional[str] = None
    latency_ms: Dict[str, float] = field(default_factory=dict)


@dataclass
class GroundingAnswer:
    prompts: List[PromptResult]
    tokens: int                     # visual tokens N_v
    latency_ms: Dict[str, float] = field(default_factory=dict)

    @property
    def scores(self):               # the best score of each answered prompt (pipeline logging)
        return [float(r.scores[r.order[0]]) for r in self.prompts if r.error is None and len(r.order)]


# --------------------------------------------------------------------------------------------
# Scene part


def neck_forward(fused, p: Params, budget: int, hook=None):
    """MinkNeck: per level (finest first) the SparseTensor of out_block features and its logit."""
    def predict_level(y, i):
        logit = gemm(y.feats, p[NECK_PREFIX + ".conv_cls.kernel"]) + p[NECK_PREFIX + ".conv_cls.bias"]
        return (y, logit), logit.max(dim=1, keepdim=True).values

    return top_down(fused, p, NECK_PREFIX, budget, predict_level, hook)


def visual_tokens(levels):
    """(feats [N, C], int coords [N, 3], level [N]): levels concatenated coarsest first."""
    order = list(range(len(levels) - 1, -1, -1))
    feats = torch.cat([levels[l][0].feats for l in order])
    coords = torch.cat([levels[l][0].coords for l in order])
    level = torch.cat([torch.full((len(levels[l][0]),), l, dtype=torch.int32) for l in order])
    return feats, coords, level


# --------------------------------------------------------------------------------------------
# Prompt part


def position_embedding(x: torch.Tensor, p: Params, prefix: str) -> torch.Tensor:
    """PositionEmbeddingLearned: Conv1d(k1) -> BatchNorm1d (eval) -> ReLU -> Conv1d(k1), rows."""
    h = prefix + ".position_embedding_head"
    y = F.linear(x, p[h + ".0.weight"][:, :, 0], p[h + ".0.bias"])
    b = p.bn(h + ".1")
    shape = y.shape
    y = F.batch_norm(y.reshape(-1, shape[-1]), b["running_mean"], b["running_var"], b["weight"], b["bias"],
                     training=False, eps=1e-5).reshape(shape)
    return F.linear(torch.relu(y), p[h + ".3.weight"][:, :, 0], p[h + ".3.bias"])


def attention(query, key, value, p: Params, prefix: str, heads: int, key_padding_mask=None,
              query_pos=None, key_pos=None):
    """mmcv MultiheadAttention (batch first, dropout 0): identity + attn(q + query_pos, k + key_pos, v).

    mmcv's fallback: without key_pos, query_pos is added to the keys when it has the keys' shape.
    """
    if key_pos is None and query_pos is not None and query_pos.shape == key.shape:
        key_pos = query_pos
    q = query if query_pos is None else query + query_pos
    k = key if key_pos is None else key + key_pos
    a = prefix + ".attn"
    out, _ = F.multi_head_attention_forward(
        q.transpose(0, 1), k.transpose(0, 1), value.transpose(0, 1), q.shape[-1], heads,
        p[a + ".in_proj_weight"], p[a + ".in_proj_bias"], None, None, False, 0.0,
        p[a + ".out_proj.weight"], p[a + ".out_proj.bias"], training=False,
        key_padding_mask=key_padding_mask, need_weights=False)
    return query + out.transpose(0, 1)


def _ln(x, p: Params, prefix: str):
    return F.layer_norm(x, (x.shape[-1],), p[prefix + ".weight"], p[prefix + ".bias"], 1e-5)


def reg_branch(x, p: Params):
    r = "bbox_head.reg_branches.0"
    x = torch.relu(F.linear(x, p[r + ".0.weight"], p[r + ".0.bias"]))
    x = torch.relu(F.linear(x, p[r + ".2.weight"], p[r + ".2.bias"]))
    return F.linear(x, p[r + ".4.weight"], p[r + ".4.bias"])


def decode_boxes(seeds: torch.Tensor, delta: torch.Tensor) -> torch.Tensor:
    """Baseline coder: centre = seed + d[0:3], size = clamp(exp(d[3:6]), 0.02), Euler = d[6:9]."""
    return torch.cat((delta[..., :3] + seeds, torch.exp(delta[..., 3:6]).clamp(min=MIN_SIZE), delta[..., 6:9]), dim=-1)


def contrastive(visual, text, text_mask, p: Params, visual_mask=None):
    """ContrastiveEmbed (log_scale auto, bias): [.., Nq, Lt] -> padded to 256 text positions with -inf."""
    res = visual @ text.transpose(-1, -2) / math.sqrt(visual.shape[-1]) + p["bbox_head.cls_branches.0.bias"]
    res = res.masked_fill(~text_mask[:, None, :], float("-inf"))
    if visual_mask is not None:
        res = res.masked_fill(~visual_mask[:, :, None], float("-inf"))
    out = torch.full(res.shape[:-1] + (MAX_TEXT_LEN,), float("-inf"))
    out[..., :res.shape[-1]] = res
    return out


def top_rows(values: torch.Tensor, k: int) -> torch.Tensor:
    """The k largest, best first, ties to the lower index (torch.topk leaves ties open)."""
    return torch.sort(values, descending=True, stable=True).indices[:k]


def decoder_layer(q, query_pos, feats, key_pos, text, text_pad, p: Params, prefix: str, heads: int):
    q = _ln(attention(q, q, q, p, prefix + ".self_attn", heads, query_pos=query_pos, key_pos=query_pos),
            p, prefix + ".norms.0")
    q = _ln(attention(q, text, text, p, prefix + ".cross_attn_text", heads, key_padding_mask=text_pad,
                      query_pos=query_pos), p, prefix + ".norms.1")
    q = _ln(attention(q, feats, feats, p, prefix + ".cross_attn", heads, query_pos=query_pos, key_pos=key_pos),
            p, prefix + ".norms.2")
    f = prefix + ".ffn.layers"
    h = torch.relu(F.linear(q, p[f + ".0.0.weight"], p[f + ".0.0.bias"]))
    q = q + F.linear(h, p[f + ".1.weight"], p[f + ".1.bias"])
    return _ln(q, p, prefix + ".norms.3")


def num_decoder_layers(p: Params) -> int:
    n = 0
    while p.has(f"decoder.layers.{n}.norms.0.weight"):
        n += 1
    return n


class Grounder:
    def __init__(self, state_dict, config: GrounderConfig):
        self.p = Params(state_dict)
        self.cfg = config
        self.prompts = []           # (text, ids, truncated, error) set before run()

    def image_features(self, images, chunk: int = 4, dump: Dumper = None, view_names=None):
        return image_features(self.p, images, chunk, dump, view_names)

    # -- scene ---------------------------------------------------------------------------
    def scene(self, points, image_maps, proj, scale, dump: Dumper, times: Dict[str, float]):
        """Visual tokens (feats, float coords in metres, int coords, level) and the key positions."""
        cfg = self.cfg
        fused = encode_scene(self.p, points, image_maps, proj, scale, cfg.voxel_size, dump, times)
        t0 = time.perf_counter() - dump.seconds

        def hook(name, value):
            if isinstance(value, torch.Tensor):
                dump.save(f"neck_{name}", value)
            else:
                if not name.endswith("_out"):
                    dump.save(f"neck_{name}_coords", value.coords)
                dump.save(f"neck_{name}_feats", value.feats)

        levels = neck_forward(fused, self.p, cfg.prune_budget, hook if dump else None)
        for l, (y, logit) in enumerate(levels):
            dump.save(f"neck_level{l}_coords", y.coords)
            dump.save(f"neck_level{l}_score", logit)
        feats, icoords, level = visual_tokens(levels)
        coords = icoords.to(torch.int32) * cfg.voxel_size
        key_pos = position_embedding(coords, self.p, "decoder.cross_posembed")
        dump.save("visual_feats", feats)
        dump.save("visual_coords", icoords)
        dump.save("visual_level", level)
        dump.save("key_pos", key_pos)
        times["neck"] = (time.perf_counter() - dump.seconds - t0) * 1e3
        return feats, coords, key_pos

    # -- one prompt ------------------------------------------------------------------------
    def text_features(self, ids: List[int], dump: Dumper) -> torch.Tensor:
        cfg = self.cfg
        t = torch.tensor([ids], dtype=torch.int64)
        mask = torch.ones_like(t)
        hook = (lambda name, x: dump.save(name, x[0])) if dump else None
        hidden = roberta_forward(t, mask, self.p, "text_encoder", cfg.text_heads, cfg.text_eps, hook)
        text = F.linear(hidden, self.p["text_feat_map.weight"], self.p["text_feat_map.bias"])
        dump.save("text_feats", text[0])
        return text

    def decode(self, feats, coords, key_pos, text, dump: Dumper):
        """Boxes [Q, 9] and scores [Q] of the last layer, queries in selection order."""
        cfg, p = self.cfg, self.p
        heads = cfg.decoder_heads
        text_mask = torch.ones(text.shape[:2], dtype=torch.bool)
        enc = contrastive(feats[None], text, text_mask, p)[0]          # [N, 256]
        enc_max = enc.max(dim=-1).values
        q_count = min(cfg.num_queries, len(feats))
        idx = top_rows(enc_max, q_count)
        seeds = coords[idx]
        boxes = decode_boxes(seeds, reg_branch(feats[idx], p))
        q = feats[idx][None]
        dump.save("enc_scores", enc_max)
        dump.save("query_index", idx)
        dump.save("query_init_boxes", boxes)
        fk, kp = feats[None], key_pos[None]
        hidden = None
        for l in range(num_decoder_layers(p)):
            query_pos = position_embedding(boxes[None], p, "decoder.self_posembed")
            q = decoder_layer(q, query_pos, fk, kp, text, None, p, f"decoder.layers.{l}", heads)
            boxes = decode_boxes(seeds, reg_branch(q[0], p))
            hidden = _ln(q, p, "decoder.norm")
            dump.save(f"decoder_layer{l}_query", q[0])
            dump.save(f"decoder_layer{l}_boxes", boxes)
            if dump:
                dump.save(f"decoder_layer{l}_scores",
                          torch.sigmoid(contrastive(hidden, text, text_mask, p)[0]).max(dim=-1).values)
        scores = torch.sigmoid(contrastive(hidden, text, text_mask, p)[0]).max(dim=-1).values
        dump.save("boxes", boxes)
        dump.save("scores", scores)
        return boxes, scores

    def ground(self, feats, coords, key_pos, text: str, ids: List[int], truncated: bool,
               dump: Dumper) -> PromptResult:
        r = PromptResult(text, list(ids), truncated)
        t0 = time.perf_counter() - dump.seconds
        dump.save("tokens", np.asarray(ids, dtype=np.int32))
        tf = self.text_features(ids, dump)
        t1 = time.perf_counter() - dump.seconds
        if len(feats) == 0:
            r.boxes, r.scores = np.zeros((0, 9), np.float32), np.zeros(0, np.float32)
        else:
            boxes, scores = self.decode(feats, coords, key_pos, tf, dump)
            r.boxes, r.scores = boxes.numpy(), scores.numpy()
        r.order = top_rows(torch.from_numpy(r.scores), len(r.scores)).numpy()
        dump.save("order", r.order)
        t2 = time.perf_counter() - dump.seconds
        r.latency_ms = {"text_encoder": (t1 - t0) * 1e3, "decoder": (t2 - t1) * 1e3}
        return r

    def run(self, points, image_maps, proj, scale, dump: Dumper = None) -> GroundingAnswer:
        """The scene once, then every prompt of self.prompts on it."""
        dump = dump or Dumper(None)
        times: Dict[str, float] = {}
        dump.save("points", points)
        t0 = time.perf_counter() - dump.seconds
        if len(points):
            feats, coords, key_pos = self.scene(points, image_maps, proj, scale, dump, times)
        else:
            feats, coords, key_pos = torch.zeros(0, 1), torch.zeros(0, 3), torch.zeros(0, 1)
        t1 = time.perf_counter() - dump.seconds
        results = []
        for i, (text, ids, truncated, error) in enumerate(self.prompts):
            if error is not None:
                results.append(PromptResult(text, [], False, error=error))
                continue
            results.append(self.ground(feats, coords, key_pos, text, ids, truncated, dump.sub(f"prompt_{i:02d}")))
        times["scene"] = (t1 - t0) * 1e3
        times["prompts"] = (time.perf_counter() - dump.seconds - t1) * 1e3
        times["total"] = times["scene"] + times["prompts"]
        return GroundingAnswer(results, len(feats), times)
