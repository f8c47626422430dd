"""RoBERTa (transformers RobertaModel, inference) on official `text_encoder.` keys.

Embeddings: word + token type 0, plus the absolute position of each token, where positions
count real tokens from padding_idx + 1 (create_position_ids_from_input_ids: cumsum(id != pad)
times the mask, plus pad; padding gets position pad), then LayerNorm. Then post-norm layers:
self-attention (scores / sqrt(head_dim), additive mask (1 - mask) * -10000, softmax), output
projection + residual -> LayerNorm, exact-erf GELU feed-forward + residual -> LayerNorm. The
pooler is not used. Widths and the layer count come from the tensors; heads and epsilon are
arguments (not in any shape).
"""
import math
from typing import Callable, Optional

import torch
import torch.nn.functional as F

from .checkpoint import Params

Hook = Optional[Callable[[str, torch.Tensor], None]]
PAD_ID = 1


def position_ids(ids: torch.Tensor, pad: int = PAD_ID) -> torch.Tensor:
    """[B, L] int64: cumsum(id != pad) * (id != pad) + pad (real tokens start at pad + 1)."""
    mask = ids.ne(pad).int()
    return (torch.cumsum(mask, dim=1).type_as(mask) * mask).long() + pad


def num_layers(p: Params, prefix: str = "text_encoder") -> int:
    n = 0
    while p.has(f"{prefix}.encoder.layer.{n}.attention.self.query.weight"):
        n += 1
    return n


def _linear(x, p: Params, prefix: str):
    return F.linear(x, p[prefix + ".weight"], p[prefix + ".bias"])


def _ln(x, p: Params, prefix: str, eps: float):
    return F.layer_norm(x, (x.shape[-1],), p[prefix + ".weight"], p[prefix + ".bias"], eps)


def embeddings(ids: torch.Tensor, p: Params, prefix: str = "text_encoder", eps: float = 1e-5,
               pad: int = PAD_ID) -> torch.Tensor:
    e = prefix + ".embeddings"
    x = F.embedding(ids, p[e + ".word_embeddings.weight"])
    x = x + p[e + ".token_type_embeddings.weight"][0]
    x = x + F.embedding(position_ids(ids, pad), p[e + ".position_embeddings.weight"])
    return _ln(x, p, e + ".LayerNorm", eps)


def layer_forward(x: torch.Tensor, ext_mask: torch.Tensor, p: Params, prefix: str, heads: int,
                  eps: float) -> torch.Tensor:
    b, length, hidden = x.shape
    d = hidden // heads

    def split(t):
        return t.view(b, length, heads, d).permute(0, 2, 1, 3)

    q = split(_linear(x, p, prefix + ".attention.self.query"))
    k = split(_linear(x, p, prefix + ".attention.self.key"))
    v = split(_linear(x, p, prefix + ".attention.self.value"))
    scores = torch.matmul(q, k.transpose(-1, -2)) / math.sqrt(d) + ext_mask
    ctx = torch.matmul(torch.softmax(scores, dim=-1), v).permute(0, 2, 1, 3).reshape(b, length, hidden)
    a = _ln(_linear(ctx, p, prefix + ".attention.output.dense") + x, p, prefix + ".attention.output.LayerNorm", eps)
    h = F.gelu(_linear(a, p, prefix + ".intermediate.dense"))
    return _ln(_linear(h, p, prefix + ".output.dense") + a, p, prefix + ".output.LayerNorm", eps)


def roberta_forward(ids: torch.Tensor, attention_mask: torch.Tensor, p: Params, prefix: str = "text_encoder",
                    heads: int = 12, eps: float = 1e-5, hook: Hook = None) -> torch.Tensor:
    """ids, attention_mask [B, L] -> last_hidden_state [B, L, H]."""
    x = embeddings(ids, p, prefix, eps)
    if hook:
        hook("text_embeddings", x)
    ext = (1.0 - attention_mask[:, None, None, :].to(x.dtype)) * -10000.0
    for i in range(num_layers(p, prefix)):
        x = layer_forward(x, ext, p, f"{prefix}.encoder.layer.{i}", heads, eps)
        if hook:
            hook(f"text_layer{i}", x)
    return x
