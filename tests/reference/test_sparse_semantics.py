"""MinkowskiEngine semantics of the reference's sparse layers, against hand-computed cases."""
import unittest

import numpy as np
import torch

import refcase  # noqa: F401  (puts tools/reference on the path)
from epref import sparse_ops as ops
from epref.sparse import SparseTensor, kernel_offsets, strided_coords, voxelize


def st(coords, feats, stride):
    return SparseTensor(torch.tensor(coords, dtype=torch.int64),
                        torch.tensor(feats, dtype=torch.float32).reshape(len(coords), -1), stride)


def rows(x):
    """{coordinate tuple: feature list} of a sparse tensor."""
    return {tuple(c): f for c, f in zip(x.coords.tolist(), x.feats.tolist())}


class KernelOffsets(unittest.TestCase):
    def test_x_fastest(self):
        off = kernel_offsets(3, 1).tolist()
        self.assertEqual(off[0], [-1, -1, -1])
        self.assertEqual(off[1], [0, -1, -1])
        self.assertEqual(off[3], [-1, 0, -1])
        self.assertEqual(off[9], [-1, -1, 0])
        self.assertEqual(off[13], [0, 0, 0])
        self.assertEqual(off[14], [1, 0, 0])
        self.assertEqual(off[26], [1, 1, 1])
        self.assertEqual(kernel_offsets(3, 8).tolist()[1], [0, -8, -8])
        self.assertEqual(kernel_offsets(2, 4).tolist(), [[0, 0, 0], [4, 0, 0], [0, 4, 0], [4, 4, 0],
                                                         [0, 0, 4], [4, 0, 4], [0, 4, 4], [4, 4, 4]])


class Convolution(unittest.TestCase):
    def test_stride1_is_submanifold_and_uses_offset_order(self):
        x = st([[0, 0, 0], [1, 0, 0], [0, 0, 1]], [1.0, 10.0, 100.0], 1)
        w = torch.arange(1, 28, dtype=torch.float32).reshape(27, 1, 1)   # W[k] = k + 1
        y = ops.conv(x, w)
        self.assertTrue(torch.equal(y.coords, x.coords))
        got = y.feats[:, 0].tolist()
        # (0,0,0): self k=13, (1,0,0) at +x k=14, (0,0,1) at +z k=22
        self.assertEqual(got[0], 1 * 14 + 10 * 15 + 100 * 23)
        # (1,0,0): self, (0,0,0) at -x k=12, (0,0,1) at (-1,0,+1) k=21
        self.assertEqual(got[1], 10 * 14 + 1 * 13 + 100 * 22)
        # (0,0,1): self, (0,0,0) at -z k=4, (1,0,0) at (+1,0,-1) k=5
        self.assertEqual(got[2], 100 * 14 + 1 * 5 + 10 * 6)

    def test_strided_output_coords_first_occurrence(self):
        c = torch.tensor([[3, 0, 0], [-1, 0, 0], [2, 1, 0], [0, 0, 0], [-2, 5, 0]])
        self.assertEqual(strided_coords(c, 2).tolist(),
                         [[2, 0, 0], [-2, 0, 0], [0, 0, 0], [-2, 4, 0]])
        self.assertEqual(strided_coords(c * 8, 16).tolist(),
                         [[16, 0, 0], [-16, 0, 0], [0, 0, 0], [-16, 32, 0]])

    def test_strided_conv_window_anchored_at_output(self):
        x = st([[3, 0, 0], [-1, 0, 0], [2, 1, 0], [0, 0, 0]], [1.0, 2.0, 4.0, 8.0], 1)
        w = torch.arange(1, 28, dtype=torch.float32).reshape(27, 1, 1)
        y = ops.conv(x, w, stride=2)
        self.assertEqual(y.stride, 2)
        got = rows(y)
        self.assertEqual(list(got), [(2, 0, 0), (-2, 0, 0), (0, 0, 0)])
        # o=(2,0,0) reads o-1..o+1: (3,0,0) at +x (k=14), (2,1,0) at +y (k=16)
        self.assertEqual(got[(2, 0, 0)][0], 1 * 15 + 4 * 17)
        # o=(-2,0,0): (-1,0,0) at +x (k=14)
        self.assertEqual(got[(-2, 0, 0)][0], 2 * 15)
        # o=(0,0,0): self (k=13) and (-1,0,0) at -x (k=12)
        self.assertEqual(got[(0, 0, 0)][0], 8 * 14 + 2 * 13)

    def test_downsample_reads_only_the_corner_child(self):
        x = st([[3, 0, 0], [-1, 0, 0], [2, 1, 0], [0, 0, 0]], [1.0, 2.0, 4.0, 8.0], 1)
        main = ops.conv(x, torch.ones(27, 1, 1), stride=2)
        down = ops.conv(x, torch.full((1, 1, 1), 3.0), stride=2, out=main)
        self.assertTrue(torch.equal(down.coords, main.coords))           # shared map
        got = rows(down)
        self.assertEqual(got[(2, 0, 0)], [0.0])      # children (3,0,0), (2,1,0): no corner
        self.assertEqual(got[(-2, 0, 0)], [0.0])     # child (-1,0,0) is not the corner
        self.assertEqual(got[(0, 0, 0)], [24.0])     # corner (0,0,0) present

    def test_max_pool(self):
        x = st([[4, 0, 0], [6, 2, 2], [0, 0, 0], [2, 0, 0]], [[1, 9], [5, 2], [3, 3], [7, 1]], 2)
        y = ops.max_pool(x)
        self.assertEqual(y.stride, 4)
        self.assertEqual(rows(y), {(4, 0, 0): [5, 9], (0, 0, 0): [7, 3]})
        self.assertEqual(y.coords.tolist()[0], [4, 0, 0])

    def test_generative_transpose_children(self):
        x = st([[8, 0, 0], [0, 8, 0]], [1.0, 2.0], 8)
        w = torch.arange(1, 9, dtype=torch.float32).reshape(8, 1, 1)
        y = ops.generative_transpose(x, w)
        self.assertEqual(y.stride, 4)
        self.assertEqual(y.coords[:8].tolist(), [[8, 0, 0], [12, 0, 0], [8, 4, 0], [12, 4, 0],
                                                  [8, 0, 4], [12, 0, 4], [8, 4, 4], [12, 4, 4]])
        self.assertEqual(y.coords[8].tolist(), [0, 8, 0])
        self.assertEqual(y.feats[:, 0].tolist(), [1, 2, 3, 4, 5, 6, 7, 8, 2, 4, 6, 8, 10, 12, 14, 16])

    def test_union_add(self):
        a = st([[0, 0, 0], [4, 0, 0]], [1.0, 2.0], 4)
        b = st([[4, 0, 0], [0, 4, 0], [8, 8, 8]], [10.0, 20.0, 30.0], 4)
        y = ops.union_add(a, b)
        self.assertEqual(y.coords.tolist(), [[0, 0, 0], [4, 0, 0], [0, 4, 0], [8, 8, 8]])
        self.assertEqual(y.feats[:, 0].tolist(), [1, 12, 20, 30])


class DenseEquivalence(unittest.TestCase):
    """On a fully occupied grid, ME convolutions are dense cross-correlations (zero padding)."""

    def setUp(self):
        torch.manual_seed(0)
        n = 6
        g = torch.stack(torch.meshgrid(torch.arange(n), torch.arange(n), torch.arange(n),
                                       indexing="ij"), -1).reshape(-1, 3)
        self.coords = g[torch.randperm(len(g))]                  # any row order
        self.dense = torch.randn(1, 4, n, n, n)                   # [1, C, x, y, z]
        c = self.coords
        self.feats = self.dense[0, :, c[:, 0], c[:, 1], c[:, 2]].t().contiguous()
        self.w = torch.randn(27, 4, 5)

    def dense_weight(self):
        # W[ix + 3 iy + 9 iz] is [Cin, Cout]; conv3d wants [Cout, Cin, kx, ky, kz]
        return self.w.reshape(3, 3, 3, 4, 5).permute(4, 3, 2, 1, 0).contiguous()

    def test_stride1(self):
        y = ops.conv(SparseTensor(self.coords, self.feats, 1), self.w)
        ref = torch.nn.functional.conv3d(self.dense, self.dense_weight(), padding=1)[0]
        c = y.coords
        np.testing.assert_allclose(y.feats.numpy(), ref[:, c[:, 0], c[:, 1], c[:, 2]].t().numpy(),
                                   rtol=1e-5, atol=1e-5)

    def test_stride2(self):
        y = ops.conv(SparseTensor(self.coords, self.feats, 1), self.w, stride=2)
        ref = torch.nn.functional.conv3d(self.dense, self.dense_weight(), padding=1, stride=2)[0]
        c = torch.div(y.coords, 2, rounding_mode="floor")
        self.assertEqual(len(y), 27)
        np.testing.assert_allclose(y.feats.numpy(), ref[:, c[:, 0], c[:, 1], c[:, 2]].t().numpy(),
                                   rtol=1e-5, atol=1e-5)


class Pruning(unittest.TestCase):
    def test_interpolation_missing_neighbours_are_zero(self):
        score = st([[0, 0, 0], [8, 0, 0]], [2.0, 4.0], 8)
        q = torch.tensor([[0, 0, 0], [4, 0, 0], [4, 4, 0], [-4, 0, 0], [16, 0, 0], [4, 4, 4]])
        got = ops.interpolate_at(score, q)[:, 0].tolist()
        self.assertEqual(got, [2.0, 3.0, 1.5, 1.0, 0.0, 0.75])

    def test_top_k_keeps_order_and_breaks_ties_low_first(self):
        s = torch.tensor([1.0, 3.0, 3.0, 2.0, 3.0])
        self.assertEqual(ops.top_k_mask(s, 2).tolist(), [False, True, True, False, False])
        self.assertEqual(ops.top_k_mask(s, 9).tolist(), [True] * 5)
        x = st([[i * 4, 0, 0] for i in range(5)], [0.0, 1, 2, 3, 4], 4)
        kept = ops.select_rows(x, ops.top_k_mask(s, 3))
        self.assertEqual(kept.feats[:, 0].tolist(), [1, 2, 4])


class Voxelization(unittest.TestCase):
    def test_floor_first_occurrence(self):
        pts = torch.tensor([[0.015, 0.0, 0.0], [-0.001, 0.0, 0.0], [0.019, 0.005, 0.009],
                            [0.0, 0.0, 0.0], [-0.0101, 0.02, 0.0]])
        x = voxelize(pts, 0.01)
        self.assertEqual(x.coords.tolist(), [[1, 0, 0], [-1, 0, 0], [0, 0, 0], [-2, 2, 0]])
        self.assertTrue(torch.equal(x.feats, pts[[0, 1, 3, 4]]))

    def test_float32_true_division(self):
        rng = np.random.default_rng(1)
        p = rng.uniform(-5, 5, (200000, 3)).astype(np.float32)
        p[:1000] = np.round(p[:1000], 2)          # many values on voxel boundaries
        x = voxelize(torch.from_numpy(p), 0.01)
        want = np.floor(p / np.float32(0.01)).astype(np.int64)
        _, first = np.unique(want, axis=0, return_index=True)
        self.assertTrue(np.array_equal(x.coords.numpy(), want[np.sort(first)]))


class Norms(unittest.TestCase):
    def test_instance_norm(self):
        f = torch.tensor([[1.0, 2.0], [3.0, 2.0], [5.0, 2.0]])
        y = ops.instance_norm(f, torch.tensor([[2.0, 1.0]]), torch.tensor([[0.5, -1.0]]))
        std = np.sqrt(8 / 3 + 1e-8)
        np.testing.assert_allclose(y[:, 0].numpy(), [-2 / std * 2 + 0.5, 0.5, 2 / std * 2 + 0.5],
                                   rtol=1e-6)
        np.testing.assert_allclose(y[:, 1].numpy(), [-1.0] * 3)


if __name__ == "__main__":
    refcase.main()
