"""MinkowskiEngine layers as gather-GEMM-scatter over hashed kernel maps."""
import warnings

import torch
import torch.nn.functional as F

warnings.filterwarnings("ignore", message="scatter_reduce")   # beta API notice, torch 1.13

from .gemm import gemm
from .sparse import SparseTensor, coord_keys, kernel_map, strided_coords, unique_first


def _accumulate(x: SparseTensor, out_coords: torch.Tensor, weight: torch.Tensor,
                kernel_size: int) -> torch.Tensor:
    """out[o] = sum_k x[o + off_k] @ W[k], offsets on x's stride, k ascending."""
    out = torch.zeros((len(out_coords), weight.shape[-1]), dtype=x.feats.dtype)
    if out_coords is x.coords:
        pairs = x.table.self_map(kernel_size, x.stride)
    else:
        pairs = kernel_map(out_coords, x.table, kernel_size, x.stride)
    for k, (rows_in, rows_out) in enumerate(pairs):
        if len(rows_in):
            out.index_add_(0, rows_out, gemm(x.feats[rows_in], weight[k]))
    return out


def conv(x: SparseTensor, weight: torch.Tensor, stride: int = 1,
         out: SparseTensor = None) -> SparseTensor:
    """MinkowskiConvolution, no bias. weight [K^3, Cin, Cout] (or [Cin, Cout] for 1x1 stride 1).

    Stride 1 keeps x's coordinates (submanifold). Stride s > 1 outputs floor(c/(s t)) s t in
    first-occurrence order, or the coordinates of `out` when given (ME reuses the strided map,
    so a block's conv1 and downsample share it).
    """
    if weight.dim() == 2:
        if stride != 1:
            raise ValueError("a [Cin, Cout] kernel is a stride-1 1x1 convolution")
        return x.with_feats(gemm(x.feats, weight))
    kernel_size = round(weight.shape[0] ** (1.0 / 3.0))
    if kernel_size ** 3 != weight.shape[0]:
        raise ValueError(f"kernel volume {weight.shape[0]} is not a cube")
    if stride == 1:
        return x.with_feats(_accumulate(x, x.coords, weight, kernel_size))
    if out is None:
        out = SparseTensor(strided_coords(x.coords, stride * x.stride), None, stride * x.stride)
    return out.with_feats(_accumulate(x, out.coords, weight, kernel_size))


def max_pool(x: SparseTensor, stride: int = 2) -> SparseTensor:
    """MinkowskiMaxPooling(kernel 2, stride 2): channel max over each cell's children."""
    cell = stride * x.stride
    coords = strided_coords(x.coords, cell)
    out = SparseTensor(coords, None, cell)
    parents = torch.div(x.coords, cell, rounding_mode="floor") * cell
    rows = out.table.lookup(parents)
    feats = torch.full((len(coords), x.feats.shape[1]), float("-inf"), dtype=x.feats.dtype)
    feats.scatter_reduce_(0, rows[:, None].expand_as(x.feats), x.feats, reduce="amax",
                          include_self=True)
    return out.with_feats(feats)


def generative_transpose(x: SparseTensor, weight: torch.Tensor) -> SparseTensor:
    """MinkowskiGenerativeConvolutionTranspose(kernel 2, stride 2), weight [8, Cin, Cout].

    Every row c gets 8 children c + t'(i, j, k) (t' = stride / 2, child index i + 2j + 4k);
    rows are parent-major, children in child-index order.
    """
    if weight.shape[0] != 8:
        raise ValueError("a generative transposed convolution here has kernel 2 (8 children)")
    child = x.stride // 2
    offs = torch.tensor([[i, j, k] for k in (0, 1) for j in (0, 1) for i in (0, 1)],
                        dtype=torch.int64) * child
    n, cout = len(x), weight.shape[2]
    coords = (x.coords[:, None, :] + offs[None]).reshape(-1, 3)
    feats = torch.empty((n, 8, cout), dtype=x.feats.dtype)
    for k in range(8):
        feats[:, k] = gemm(x.feats, weight[k])
    return SparseTensor(coords, feats.reshape(n * 8, cout), child)


def union_add(a: SparseTensor, b: SparseTensor) -> SparseTensor:
    """ME sparse addition of two maps: a's rows in order, then b's new rows in order; a + b."""
    if a.stride != b.stride:
        raise ValueError(f"union of strides {a.stride} and {b.stride}")
    rows_in_a = a.table.lookup(b.coords)
    new = torch.nonzero(rows_in_a < 0).squeeze(1)
    coords = torch.cat([a.coords, b.coords[new]])
    feats = torch.cat([a.feats, torch.zeros((len(new), a.feats.shape[1]), dtype=a.feats.dtype)])
    target = rows_in_a.clone()
    target[new] = len(a) + torch.arange(len(new), dtype=torch.int64)
    feats[target] = feats[target] + b.feats
    return SparseTensor(coords, feats, a.stride)


def interpolate_at(score: SparseTensor, query: torch.Tensor) -> torch.Tensor:
    """ME features_at_coordinates: trilinear on score's lattice, absent neighbours count 0.

    Neighbours n = floor(q/T) T + T d, d in {0,1}^3, weight prod(1 - |q - n| / T), summed in the
    order of d with bit 2 = x, bit 1 = y, bit 0 = z (ME's loop order). No renormalisation.
    """
    t = score.stride
    lower = torch.div(query, t, rounding_mode="floor") * t
    qf = query.to(torch.float32)
    out = torch.zeros((len(query), score.feats.shape[1]), dtype=score.feats.dtype)
    for n in range(8):
        d = torch.tensor([(n >> 2) & 1, (n >> 1) & 1, n & 1], dtype=torch.int64)
        corner = lower + d * t
        w = torch.ones(len(query), dtype=torch.float32)
        for axis in range(3):
            w = w * (1 - torch.abs(qf[:, axis] - corner[:, axis].to(torch.float32)) / t)
        rows = score.table.lookup(corner)
        hit = rows >= 0
        out[hit] += w[hit, None] * score.feats[rows[hit]]
    return out


def top_k_mask(scores: torch.Tensor, k: int) -> torch.Tensor:
    """The k highest scores (ties: lower row first) as a boolean row mask; all rows if fewer."""
    n = len(scores)
    mask = torch.zeros(n, dtype=torch.bool)
    if n <= k:
        mask[:] = True
        return mask
    order = torch.sort(scores, descending=True, stable=True).indices
    mask[order[:k]] = True
    return mask


def select_rows(x: SparseTensor, mask: torch.Tensor) -> SparseTensor:
    """MinkowskiPruning: kept rows in their order."""
    return SparseTensor(x.coords[mask], x.feats[mask], x.stride)


def batch_norm(feats: torch.Tensor, p: dict, eps: float = 1e-5) -> torch.Tensor:
    """Eval-mode BatchNorm1d over rows with running statistics."""
    return F.batch_norm(feats, p["running_mean"], p["running_var"], p["weight"], p["bias"],
                        training=False, eps=eps)


def instance_norm(feats: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
    """MinkowskiInstanceNorm of one sample: (f - mean) / sqrt(biased var + 1e-8) * w + b."""
    mean = feats.mean(dim=0, keepdim=True)
    centered = feats - mean
    var = (centered ** 2).mean(dim=0, keepdim=True)
    inv_std = 1 / (var + 1e-8).sqrt()
    return (centered * inv_std) * weight + bias


def first_occurrence_rows(coords: torch.Tensor) -> torch.Tensor:
    """Rows of the first occurrence of each distinct coordinate (used by tests and tools)."""
    return unique_first(coord_keys(coords))
