"""Sparse tensors on integer coordinates, with MinkowskiEngine's semantics (one batch sample).

Coordinates are int64 N x 3 in input-voxel units (1 cm), multiples of the tensor stride.
Lookups hash a coordinate to one int64 key and search a sorted copy of the keys
(torch.searchsorted), so every kernel map is built without MinkowskiEngine.
Row orders are deterministic (first occurrence); NOTES.md section 3 lists them.
"""
from dataclasses import dataclass
from typing import Optional

import torch

_BITS = 21
_OFFSET = 1 << (_BITS - 1)           # coordinates must lie in [-2^20, 2^20)
_MASK = (1 << _BITS) - 1


def coord_keys(coords: torch.Tensor) -> torch.Tensor:
    """int64 key per row; distinct coordinates give distinct keys."""
    c = coords.to(torch.int64)
    if c.numel() and (int(c.min()) < -_OFFSET or int(c.max()) >= _OFFSET):
        raise ValueError(f"sparse coordinates outside [-{_OFFSET}, {_OFFSET}) voxels")
    c = c + _OFFSET
    return (c[:, 0] << (2 * _BITS)) | (c[:, 1] << _BITS) | c[:, 2]


def unique_first(keys: torch.Tensor) -> torch.Tensor:
    """Row indices of the first occurrence of every distinct key, in ascending row order."""
    if keys.numel() == 0:
        return torch.zeros(0, dtype=torch.int64)
    sorted_keys, perm = torch.sort(keys, stable=True)     # equal keys keep row order
    starts = torch.ones(len(keys), dtype=torch.bool)
    starts[1:] = sorted_keys[1:] != sorted_keys[:-1]
    return torch.sort(perm[starts]).values


class CoordTable:
    """Sorted keys of one coordinate set: key -> row lookups."""

    def __init__(self, coords: torch.Tensor):
        keys = coord_keys(coords)
        self.sorted_keys, self.order = torch.sort(keys)
        self.size = len(keys)
        self.coords = coords
        self._self_maps = {}        # (kernel size, step) -> kernel map onto these coordinates

    def self_map(self, kernel_size: int, step: int):
        """kernel_map(self.coords, self, ...), computed once (stride-1 convs share it)."""
        key = (kernel_size, step)
        if key not in self._self_maps:
            self._self_maps[key] = kernel_map(self.coords, self, kernel_size, step)
        return self._self_maps[key]

    def lookup(self, coords: torch.Tensor) -> torch.Tensor:
        """Row of each query coordinate, or -1 where it is absent."""
        q = coord_keys(coords)
        if self.size == 0:
            return torch.full((len(q),), -1, dtype=torch.int64)
        pos = torch.searchsorted(self.sorted_keys, q).clamp_(max=self.size - 1)
        hit = self.sorted_keys[pos] == q
        return torch.where(hit, self.order[pos], torch.full_like(pos, -1))


@dataclass
class SparseTensor:
    coords: torch.Tensor             # int64 N x 3
    feats: torch.Tensor              # float32 N x C, same row order
    stride: int
    _table: Optional[CoordTable] = None

    @property
    def table(self) -> CoordTable:
        if self._table is None:
            self._table = CoordTable(self.coords)
        return self._table

    def with_feats(self, feats: torch.Tensor) -> "SparseTensor":
        """Same coordinates (and lookup table), new features."""
        return SparseTensor(self.coords, feats, self.stride, self._table)

    def __len__(self):
        return len(self.coords)


def kernel_offsets(kernel_size: int, step: int) -> torch.Tensor:
    """K^3 x 3 offsets, index k = ix + K*iy + K^2*iz (x fastest); odd K centred, even K from 0."""
    r = torch.arange(kernel_size, dtype=torch.int64)
    if kernel_size % 2 == 1:
        r = r - kernel_size // 2
    r = r * step
    iz, iy, ix = torch.meshgrid(r, r, r, indexing="ij")
    return torch.stack([ix.reshape(-1), iy.reshape(-1), iz.reshape(-1)], dim=1)


def kernel_map(out_coords: torch.Tensor, table: CoordTable, kernel_size: int, step: int):
    """Per kernel offset k: (input rows, output rows) with input = output + offset_k present."""
    pairs = []
    for off in kernel_offsets(kernel_size, step):
        rows_in = table.lookup(out_coords + off)
        hit = rows_in >= 0
        pairs.append((rows_in[hit], torch.nonzero(hit).squeeze(1)))
    return pairs


def strided_coords(coords: torch.Tensor, cell: int) -> torch.Tensor:
    """floor(c / cell) * cell per axis, distinct, in order of first occurrence."""
    parents = torch.div(coords, cell, rounding_mode="floor") * cell
    return parents[unique_first(coord_keys(parents))]


def voxelize(points: torch.Tensor, voxel_size: float) -> SparseTensor:
    """floor(xyz / voxel_size) (float32 division); the first point of a voxel is its feature."""
    pts = points.to(torch.float32)
    coords = torch.floor(pts / voxel_size).to(torch.int64)
    first = unique_first(coord_keys(coords))
    return SparseTensor(coords[first], pts[first].clone(), 1)
