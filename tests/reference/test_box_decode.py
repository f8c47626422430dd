"""6D rotation (y primary) -> ZXY Euler and the box decode from min-corner anchors."""
import math
import unittest

import numpy as np
import torch

import refcase  # noqa: F401
from epref.box_decode import (decode_boxes, euler_zxy_to_matrix, matrix_to_euler_zxy,
                              ortho6d_to_matrix)


def rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


def rx(a):
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def ry(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


class SixD(unittest.TestCase):
    def test_y_is_primary(self):
        x_raw = torch.tensor([[1.0, 0.7, 0.2]])
        y_raw = torch.tensor([[0.0, 2.0, 0.0]])
        m = ortho6d_to_matrix(x_raw, y_raw)[0]
        np.testing.assert_allclose(m[:, 1].numpy(), [0, 1, 0], atol=1e-7)      # y kept
        np.testing.assert_allclose((m.T @ m).numpy(), np.eye(3), atol=1e-6)
        self.assertGreater(float(torch.det(m)), 0.999)
        self.assertGreater(float(m[0, 0]), 0.9)                               # x ~ x_raw, orthogonalised

    def test_round_trip_zxy(self):
        rng = np.random.default_rng(0)
        for _ in range(50):
            a, b, g = rng.uniform(-3.1, 3.1), rng.uniform(-1.5, 1.5), rng.uniform(-3.1, 3.1)
            r = rz(a) @ rx(b) @ ry(g)
            m = ortho6d_to_matrix(torch.tensor(r[:, 0:1].T * 2.5, dtype=torch.float32),
                                  torch.tensor(r[:, 1:2].T * 0.3, dtype=torch.float32))
            e = matrix_to_euler_zxy(m)[0].numpy()
            np.testing.assert_allclose(e, [a, b, g], atol=2e-5)
            back = euler_zxy_to_matrix(torch.tensor([[a, b, g]], dtype=torch.float32))[0]
            np.testing.assert_allclose(back.numpy(), r, atol=1e-6)

    def test_hand_formulas(self):
        # R = Rz(90deg): x -> +y, y -> -x. alpha = atan2(-R01, R11) = atan2(1, 0) = pi/2.
        m = torch.tensor([[[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]])
        np.testing.assert_allclose(matrix_to_euler_zxy(m)[0].numpy(), [math.pi / 2, 0, 0], atol=1e-7)
        # pure pitch about x: beta = asin(R21)
        m = torch.tensor(rx(0.4), dtype=torch.float32)[None]
        np.testing.assert_allclose(matrix_to_euler_zxy(m)[0].numpy(), [0, 0.4, 0], atol=1e-6)


class Decode(unittest.TestCase):
    def test_identity_rotation(self):
        p = torch.tensor([[0.08, 0.16, 0.24]])
        d = torch.tensor([[0.5, 1.5, 1.0, 1.0, 0.2, 0.4, 1, 0, 0, 0, 1, 0]])
        b = decode_boxes(p, d)[0].numpy()
        np.testing.assert_allclose(b, [0.08 + 0.5, 0.16, 0.24 + 0.1, 2.0, 2.0, 0.6, 0, 0, 0], atol=1e-6)

    def test_shift_rotated_into_the_world(self):
        # yaw 90 degrees: x_raw = (0, 1, 0), y_raw = (-1, 0, 0); the local +x shift becomes +y
        p = torch.tensor([[1.0, 2.0, 3.0]])
        d = torch.tensor([[0.0, 2.0, 1.0, 1.0, 1.0, 1.0, 0, 1, 0, -1, 0, 0]])
        b = decode_boxes(p, d)[0].numpy()
        np.testing.assert_allclose(b[:3], [1.0, 3.0, 3.0], atol=1e-6)
        np.testing.assert_allclose(b[3:6], [2.0, 2.0, 2.0])
        np.testing.assert_allclose(b[6:], [math.pi / 2, 0, 0], atol=1e-6)


if __name__ == "__main__":
    refcase.main()
