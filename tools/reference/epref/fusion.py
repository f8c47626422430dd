"""Isomorphic point/image fusion: nearest grid_sample at voxel min corners (detection) or at
given points (the occupancy grid's cell centres), view averaging.

Follows the official batch_point_sample: the numerator sums the sample of every view (also
views where the point is invalid but the rounded index lands inside the map); the divisor
counts only the strictly valid views (CONFIRMED.md item 4).
"""
import numpy as np
import torch
import torch.nn.functional as F

from .image_input import INPUT_SIZE


def projection_matrices(views, axis_align: np.ndarray) -> torch.Tensor:
    """[V, 4, 4] float32 K_c @ E_v, E_v = inv(A T_v) in float64 cast to float32 (official)."""
    mats = []
    for v in views:
        extrinsic = torch.from_numpy(np.linalg.inv(axis_align @ v.cam2global).astype(np.float32))
        intrinsic = torch.from_numpy(v.cam2img.astype(np.float32))
        mats.append(intrinsic @ extrinsic)
    return torch.stack(mats)


def sample_views(coords: torch.Tensor, maps: torch.Tensor, proj: torch.Tensor,
                 scale_factor: torch.Tensor, voxel_size: float = 0.01):
    """coords int [N, 3]; maps [V, C, H, W]; proj [V, 4, 4]; scale_factor (w_scale, h_scale).

    Returns (image features [N, C] averaged the official way, valid-view count int32 [N],
    per-view samples [V, N, C]). The projected point is the voxel's min corner.
    """
    return sample_points(coords.to(torch.int32) * voxel_size, maps, proj, scale_factor)


def sample_points(points: torch.Tensor, maps: torch.Tensor, proj: torch.Tensor,
                  scale_factor: torch.Tensor):
    """sample_views at explicit float32 points [N, 3] (the occupancy grid's cell centres)."""
    v_count = proj.shape[0]
    points = points.to(torch.float32).repeat(v_count, 1, 1)
    points4 = torch.cat([points, points.new_ones(points.shape[:2] + (1,))], dim=-1)
    projected = torch.bmm(points4, proj.permute(0, 2, 1))
    uv = projected[..., :2] / projected[..., 2:3].clamp(min=1e-3)
    depth = projected[..., 2]
    img = uv * scale_factor
    coor_x, coor_y = torch.split(img, 1, dim=2)
    h = w = INPUT_SIZE
    grid = torch.cat([coor_x / w * 2 - 1, coor_y / h * 2 - 1], dim=2).unsqueeze(1)
    sampled = F.grid_sample(maps, grid, mode="nearest", padding_mode="zeros",
                            align_corners=True)                      # [V, C, 1, N]
    valid = ((coor_x.squeeze(2) < w) & (coor_x.squeeze(2) > 0) & (coor_y.squeeze(2) < h)
             & (coor_y.squeeze(2) > 0) & (depth > 0))
    count = valid.sum(dim=0)
    per_view = sampled.squeeze(2)                                    # [V, C, N]
    feats = per_view.sum(dim=0).t().contiguous()
    feats[count == 0, :] = 0.0
    feats /= torch.clamp(count[:, None], min=1)
    return feats, count.to(torch.int32), per_view.permute(0, 2, 1)
