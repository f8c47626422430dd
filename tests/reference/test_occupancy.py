"""The occupancy network of the reference: grid, point rules, 3D neck layers, an end-to-end run
on real redkitchen views at tiny widths (multi-view and continuous), and its JSON record."""
import base64
import os
import tempfile
import types
import unittest

import numpy as np
import torch
import torch.nn.functional as F

import refcase
from epref import occupancy as occ
from epref.checkpoint import Params
from epref.fusion import projection_matrices, sample_points


def tiny_occupancy_state_dict(seed=3):
    import make_random_checkpoint as mrc
    return mrc.make_checkpoint("occupancy", "tiny", seed)["state_dict"]


class Grid(unittest.TestCase):
    def test_centres(self):
        c = occ.grid_centres().numpy()
        self.assertEqual(c.shape, (40, 40, 16, 3))
        self.assertEqual(c.dtype, np.float32)
        i = np.arange(40)
        np.testing.assert_allclose(c[:, 0, 0, 0], -3.2 + 0.16 * (i + 0.5), atol=1e-6)
        np.testing.assert_allclose(c[0, :, 0, 1], -3.2 + 0.16 * (i + 0.5), atol=1e-6)
        np.testing.assert_allclose(c[0, 0, :, 2], -0.78 + 0.16 * (np.arange(16) + 0.5), atol=1e-6)
        # the min corner of the grid is the point-cloud range's
        self.assertAlmostEqual(float(c[0, 0, 0, 2]) - 0.08, -0.78, places=6)

    def test_official_linspace_within_one_ulp(self):
        """The official centres (float32 linspace of the prior range, + half a step, + origin)."""
        c = occ.grid_centres()
        for a in range(3):
            lo, hi, n = occ.PRIOR_RANGE[a], occ.PRIOR_RANGE[a + 3], occ.N_VOXELS[a]
            r = torch.tensor([lo, hi])
            lin = torch.linspace(r[0], r[1], n + 1)
            lin = (lin + (lin[1] - lin[0]) / 2)[:n] + torch.tensor(occ.GRID_ORIGIN[a])
            ours = c[:, 0, 0, 0] if a == 0 else c[0, :, 0, 1] if a == 1 else c[0, 0, :, 2]
            # at most one float32 ulp of the range's extent (2.4e-7 m) apart
            self.assertLessEqual(float((lin - ours).abs().max()), float(np.spacing(np.float32(3.2))))

    def test_flattened_order_is_z_y_x(self):
        p = occ.grid_points()
        c = occ.grid_centres()
        k, j, i = 5, 7, 11
        self.assertTrue(torch.equal(p[k * 1600 + j * 40 + i], c[i, j, k]))


class Points(unittest.TestCase):
    def test_range_filter_is_strict_with_fallback(self):
        inside = np.tile(np.array([[0.0, 0.0, 0.0]], np.float32), (120, 1))
        edge = np.array([[-3.2, 0, 0], [0, 3.2, 0], [0, 0, 1.78], [0, 0, -0.78], [3.1999, -3.1999, 1.7799]],
                        np.float32)
        kept = occ.range_filter(np.concatenate([inside, edge]))
        self.assertEqual(len(kept), 121)                           # the four on the border go
        few = np.concatenate([inside[:98], edge])
        self.assertEqual(len(occ.range_filter(few)), len(few))     # 99 in range: all kept

    def test_voxelize_offset_floor_clamp_first_occurrence(self):
        pts = torch.tensor([[-3.2, -3.2, -0.78], [-3.1989, -3.2, -0.78], [-3.1999, -3.2, -0.7799],
                            [3.5, 0.0, 5.0], [-9.0, 0.0, 0.0]], dtype=torch.float32)
        x = occ.voxelize_grid(pts)
        self.assertEqual(len(x), 3)                                 # rows 1 and 2 share row 0's voxel
        self.assertEqual(x.coords[0].tolist(), [0, 0, 0])
        self.assertEqual(x.coords[1, 0].item(), 2559)               # clamped
        self.assertEqual(x.coords[1, 2].item(), 1023)
        self.assertEqual(x.coords[2, 0].item(), 0)
        lo = torch.tensor(occ.POINT_CLOUD_RANGE[:3])
        want = torch.floor((pts - lo) / torch.tensor(np.float32(0.0025))).to(torch.int64)
        want = torch.minimum(torch.maximum(want, torch.zeros(3, dtype=torch.int64)),
                             torch.tensor([2559, 2559, 1023]))
        keys = {}
        for r, c in enumerate(want.tolist()):
            keys.setdefault(tuple(c), r)
        self.assertEqual([tuple(c) for c in x.coords.tolist()], list(keys))
        self.assertTrue(torch.equal(x.feats, pts[list(keys.values())]))
        self.assertEqual(occ.sparse_voxel_size(), float(np.float32(0.0025)))

    def test_densify_maps_stride_64_rows_to_cells(self):
        from epref.sparse import SparseTensor
        coords = torch.tensor([[0, 0, 0], [64 * 39, 64 * 3, 64 * 15]])
        x = SparseTensor(coords, torch.tensor([[1.0, 2.0], [3.0, 4.0]]), 64)
        v = occ.densify(x)
        self.assertEqual(v.shape, (2, 40, 40, 16))
        self.assertEqual(v[:, 39, 3, 15].tolist(), [3.0, 4.0])
        self.assertEqual(float(v.abs().sum()), 10.0)


class Neck(unittest.TestCase):
    def test_transposed_conv_formula(self):
        """out[:, 2i+a, 2j+b, 2k+c] = sum_cin in[cin, i, j, k] W[cin, :, a, b, c]."""
        g = torch.Generator().manual_seed(1)
        x = torch.randn(1, 6, 3, 2, 4, generator=g)
        w = torch.randn(6, 5, 2, 2, 2, generator=g)
        got = F.conv_transpose3d(x, w, stride=2)[0]
        want = torch.einsum("cijk,coabd->oiajbkd", x[0], w).reshape(5, 6, 4, 8)
        torch.testing.assert_close(got, want, rtol=1e-5, atol=1e-5)

    def test_shapes_and_batch_norm_folding(self):
        p = Params(tiny_occupancy_state_dict())
        d = occ.occupancy_dims(p)
        self.assertEqual((d["fpn_channels"], d["point_channels"], d["neck_in"], d["neck_out"], d["num_classes"]),
                         (16, 32, 48, 16, 81))
        g = torch.Generator().manual_seed(2)
        x = torch.relu(torch.randn(48, 40, 40, 16, generator=g))
        seen = {}
        out = occ.neck_forward(x, p, hook=lambda n, t: seen.__setitem__(n, tuple(t.shape)))
        self.assertEqual(out.shape, (16, 40, 40, 16))
        self.assertEqual(seen["neck_x1"], (96, 20, 20, 8))
        self.assertEqual(seen["neck_x2"], (192, 10, 10, 4))
        self.assertEqual(seen["neck_up1"], (48, 40, 40, 16))
        # down_layer_1.conv1 with its BN folded the converter's way (models/FORMAT.md 7.2)
        w = p["neck_3d.down_layer_1.0.conv1.weight"].double()
        b = p.bn("neck_3d.down_layer_1.0.norm1")
        s = b["weight"].double() / torch.sqrt(b["running_var"].double() + 1e-5)
        wf = (w * s[:, None, None, None, None]).float()
        bf = (b["bias"].double() - b["running_mean"].double() * s).float()
        y = torch.relu(occ._bn3d(F.conv3d(x[None], p["neck_3d.down_layer_1.0.conv1.weight"], stride=2, padding=1),
                                 p, "neck_3d.down_layer_1.0.norm1"))
        yf = torch.relu(F.conv3d(x[None], wf, bf, stride=2, padding=1))
        torch.testing.assert_close(y, yf, rtol=1e-4, atol=1e-4)


class GridFusion(unittest.TestCase):
    def test_cell_centre_projection_and_quirk(self):
        """A view sees a cell when its centre projects strictly inside; the sum is unmasked."""
        k = np.array([[100.0, 0, 240, 0], [0, 100.0, 240, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
        views = [types.SimpleNamespace(cam2img=k, cam2global=np.eye(4))]
        proj = projection_matrices(views, np.eye(4))
        maps = (torch.arange(120 * 120, dtype=torch.float32).reshape(1, 1, 120, 120) + 1)
        pts = torch.tensor([[0.0, 0.0, 1.0], [2.41, 0.0, 1.0], [0.0, 0.0, -1.0]])
        feats, count, per_view = sample_points(pts, maps, proj, torch.ones(1, 1, 2))
        self.assertEqual(count.tolist(), [1, 0, 0])
        # u' = 240 + 241 = 481 > 480: invalid, but column round(481 * 119 / 480) = 119 is inside
        self.assertGreater(float(per_view[0, 1, 0]), 0)
        self.assertEqual(float(feats[1, 0]), 0.0)             # count 0: the cell gets 0


@unittest.skipUnless(refcase.data_path("7scenes-redkitchen"), "no ../shared/data/7scenes-redkitchen")
class RedKitchen(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        from epref.sources import open_source
        cls.scene = open_source("frames:" + refcase.data_path("7scenes-redkitchen")).select(30, 3)
        cls.net = occ.OccupancyNet(tiny_occupancy_state_dict())

    def test_multiview_answer_and_record(self):
        from epref.occ_pipeline import occupancy_record, run_occupancy_source
        with tempfile.TemporaryDirectory() as tmp, torch.no_grad():
            answers = list(run_occupancy_source(self.scene, self.net, "multiview", tmp))
            self.assertEqual(len(answers), 1)
            a = answers[0]
            self.assertEqual(a.occ.labels.shape, (40, 40, 16))
            count = np.load(os.path.join(tmp, "image_count.npy"))
            self.assertGreater(int((count > 0).sum()), 1000)      # the views see part of the grid
            self.assertLessEqual(int(count.max()), 3)
            pts = np.load(os.path.join(tmp, "points.npy"))
            self.assertTrue(occ.in_range_mask(pts).all())
            pv = np.load(os.path.join(tmp, "point_volume.npy"))
            lv3 = np.load(os.path.join(tmp, "sparse_level3_coords.npy"))
            self.assertEqual(int((np.abs(pv).sum(0) > 0).sum()), len(lv3))
            logits = np.load(os.path.join(tmp, "occ_logits.npy"))
            np.testing.assert_array_equal(logits.argmax(0), a.occ.labels)
            for name in ("image_volume", "neck_x0", "neck_y0", "neck_out0"):
                self.assertTrue(np.isfinite(np.load(os.path.join(tmp, name + ".npy"))).all(), name)
            rec = occupancy_record(a, ["empty"] + [f"c{i}" for i in range(80)])
            self.assertEqual(rec["occupancy"]["shape"], [40, 40, 16])
            self.assertEqual(rec["occupancy"]["origin"], [-3.2, -3.2, -0.78])
            self.assertEqual(rec["occupancy"]["cell_size"], 0.16)
            raw = np.frombuffer(base64.b64decode(rec["occupancy"]["labels_b64"]), np.uint8).reshape(40, 40, 16)
            np.testing.assert_array_equal(raw, a.occ.labels)

    def test_continuous_steps_accumulate_in_range_points(self):
        from epref.occ_pipeline import run_occupancy_source
        from epref.pipeline import view_cloud
        with torch.no_grad():
            answers = list(run_occupancy_source(self.scene, self.net, "continuous", answer_at={0, 2}, window=2))
        self.assertEqual([a.frame for a in answers], [v.source_index for v in self.scene.views][0:3:2])
        clouds = [view_cloud(self.scene, v) for v in self.scene.views]
        want = sum(int(occ.in_range_mask(c).sum()) for c in clouds)
        self.assertEqual(answers[-1].occ.num_points, want)


if __name__ == "__main__":
    refcase.main()
