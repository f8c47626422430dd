"""Point/image fusion: nearest sampling at voxel min corners and the official view averaging.

The official numerator sums every view's sample, also views where the voxel is invalid but
the rounded index lands inside the feature map; the divisor counts only valid views.
"""
import types
import unittest

import numpy as np
import torch

import refcase  # noqa: F401
from epref.fusion import projection_matrices, sample_views


def view(cx, cy, cam2global=None, f=100.0):
    k = np.array([[f, 0, cx, 0], [0, f, cy, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=np.float64)
    return types.SimpleNamespace(cam2img=k, cam2global=np.eye(4) if cam2global is None else cam2global)


FLIP = np.diag([1.0, -1.0, -1.0, 1.0])          # camera turned around: the point is behind it


class Quirk(unittest.TestCase):
    def setUp(self):
        # level-3 sized maps (15 x 15), one channel, every cell distinct and non-zero
        cell = torch.arange(15 * 15, dtype=torch.float32).reshape(15, 15) + 1
        self.maps = torch.stack([cell, cell * 10, cell * 100])[:, None]      # [3 views, 1, 15, 15]
        self.scale = torch.ones(3, 1, 2)
        self.coords = torch.tensor([[0, 0, 100]])                            # (0, 0, 1 m)

    def test_invalid_view_inside_the_map_is_summed_but_not_counted(self):
        views = [view(240, 240), view(485, 240), view(240, 240, FLIP)]
        proj = projection_matrices(views, np.eye(4))
        feats, count, per_view = sample_views(self.coords, self.maps, proj, self.scale)
        self.assertEqual(count.tolist(), [1])                # only view 0 is valid
        # view 0 samples cell (7, 7); view 1 (u' = 485 > 480, invalid) still samples column
        # round(485 * 14 / 480) = 14; view 2 (behind the camera) lands far outside -> 0
        v0, v1 = float(self.maps[0, 0, 7, 7]), float(self.maps[1, 0, 7, 14])
        self.assertEqual(per_view[:, 0, 0].tolist(), [v0, v1, 0.0])
        self.assertEqual(feats[0, 0].item(), v0 + v1)       # a clean average would give v0

    def test_no_valid_view_gives_zero(self):
        views = [view(482, 240), view(240, 481)]
        proj = projection_matrices(views, np.eye(4))
        feats, count, per_view = sample_views(self.coords, self.maps[:2], proj, self.scale[:2])
        self.assertEqual(count.tolist(), [0])
        self.assertGreater(float(per_view.abs().sum()), 0)  # samples exist ...
        self.assertEqual(feats[0, 0].item(), 0.0)           # ... but the voxel gets 0

    def test_average_over_valid_views(self):
        views = [view(240, 240), view(100, 300), view(470, 10)]
        proj = projection_matrices(views, np.eye(4))
        feats, count, per_view = sample_views(self.coords, self.maps, proj, self.scale)
        self.assertEqual(count.tolist(), [3])
        self.assertAlmostEqual(feats[0, 0].item(), float(per_view[:, 0, 0].sum()) / 3, places=3)


class NearestRule(unittest.TestCase):
    def test_grid_sample_equals_explicit_rounding(self):
        """ix = nearbyint(((u'/480*2 - 1) + 1) / 2 * (W - 1)) in float32 (and iy alike)."""
        rng = np.random.default_rng(7)
        n = 20000
        coords = torch.from_numpy(np.c_[rng.integers(-300, 300, (n, 2)), rng.integers(50, 400, n)])
        v = [view(rng.uniform(200, 300), rng.uniform(200, 300), f=rng.uniform(200, 400))]
        proj = projection_matrices(v, np.eye(4))
        for size in (120, 60, 30, 15):
            cell = torch.arange(size * size, dtype=torch.float32).reshape(1, 1, size, size) + 1
            _, _, got = sample_views(coords, cell, proj, torch.ones(1, 1, 2))
            p = coords.to(torch.int32) * 0.01
            h = torch.cat([p, torch.ones(n, 1)], 1) @ proj[0].T
            uv = (h[:, :2] / h[:, 2:3].clamp(min=1e-3)).numpy()
            g = uv / np.float32(480) * np.float32(2) - np.float32(1)
            idx = np.rint((g + np.float32(1)) / np.float32(2) * np.float32(size - 1))
            inside = (idx >= 0).all(1) & (idx < size).all(1)
            want = np.where(inside, idx[:, 1] * size + idx[:, 0] + 1, 0)
            np.testing.assert_array_equal(got[0, :, 0].numpy(), want.astype(np.float32))


if __name__ == "__main__":
    refcase.main()
